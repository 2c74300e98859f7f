"""The preview's expected force: the peak force the comb should feel along a planned stroke.

What the trajectory service knows is the hair surface the camera measured and where the plan puts
the comb's teeth. Each comb pose of the stroke is checked at the tips the simulator's contact
model tests (`common.comb.tip_offsets`, across the comb's width): a tip is
projected into the depth image, the measured surface on that ray is found as the path's depth is
(`depth_lookup.lookup_depth`), and the tip's depth below it is taken along the teeth. On a curved
head the ends of a straight comb sit shallower than its middle, which this sees and the planned
`comb_depth_m` alone does not.

A pose's depth is the median over its tips (the measured surface of wavy hair jumps by 1-2 cm
from pixel to pixel, and one odd tip would set the peak), and its force the comb's contact law
(`common.comb.tip_force_n`, which the simulator's contact force uses too) for a hair layer `hair_layer_m` thick
whose top is the measured surface. The camera cannot see the scalp, so the layer's thickness is
an assumption: hair thinner than that (short hair, the hairline) is stiffer than estimated, and
skin under the hair (a comb end on the neck) is not seen at all. The estimate is the largest over
the stroke. The approach and retreat lines are not checked: they run along the teeth above the
stroke's ends, never deeper than them. Neither is the transit to the approach, which the camera
cannot judge (the skull keep-out of `limits` guards it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.comb import COMB_WIDTH_M, tip_force_n, tip_offsets
from common.geometry import back_project, to_base
from services.trajectory.depth_lookup import MissingDepthError, lookup_depth

# The default scene's medium hair: the sim's layer is 2.9-5.0 cm thick (p10-p90 over the hair the
# camera sees) and its top lies ~8 mm above the surface the camera measures; with the tips 1 cm
# under the measured surface, a 3 cm layer gives the sim's forces within the tolerance its test
# states (tests/services/trajectory/test_expected_force.py; KINEMATICS.md, "Expected force").
HAIR_LAYER_M = 0.03
OCCLUDED_M = 0.01  # a tip deeper than the layer and this is behind another surface: not judged


@dataclass(frozen=True)
class ForceEstimate:
    """peak_n: the largest pose force over the stroke (N); pose: index of that pose among those
    given; depth_m (P, T): each tip's depth below the measured surface (nan: no depth there)."""

    peak_n: float
    pose: int
    depth_m: np.ndarray


def tip_depths(poses: np.ndarray, depth_mm: np.ndarray, K: np.ndarray, T_base_cam: np.ndarray,
               width_m: float = COMB_WIDTH_M) -> np.ndarray:
    """(P, T) depth (m) of each tested tip of comb poses (P, 4, 4) below the measured surface,
    along the teeth (tool z); negative above it, nan where the depth image has none nearby."""
    poses = np.asarray(poses, dtype=np.float64)
    tips = poses[:, None, :3, 3] + tip_offsets(width_m)[None, :, None] * poses[:, None, :3, 0]
    T_cam_base = np.linalg.inv(T_base_cam)
    cam = tips.reshape(-1, 3) @ T_cam_base[:3, :3].T + T_cam_base[:3, 3]
    in_front = cam[:, 2] > 1e-3
    pixels = np.column_stack([K[0, 0] * cam[:, 0] / np.where(in_front, cam[:, 2], 1.0) + K[0, 2],
                              K[1, 1] * cam[:, 1] / np.where(in_front, cam[:, 2], 1.0) + K[1, 2]])
    height, width = depth_mm.shape
    seen = in_front & (pixels[:, 0] > -0.5) & (pixels[:, 0] < width - 0.5) & (pixels[:, 1] > -0.5) & (pixels[:, 1] < height - 0.5)
    z = np.full(len(cam), np.nan)
    look = np.flatnonzero(seen)
    while look.size:  # tips over a hole in the depth have no surface to measure against
        try:
            z[look] = lookup_depth(depth_mm, pixels[look])[0]
            break
        except MissingDepthError as exc:
            look = np.delete(look, exc.indices)
    surface = to_base(back_project(pixels, z, K), T_base_cam).reshape(tips.shape)
    teeth = poses[:, None, :3, 2]
    return np.einsum("ptk,ptk->pt", tips - surface, teeth)


def expected_force(poses: np.ndarray, depth_mm: np.ndarray, K: np.ndarray, T_base_cam: np.ndarray,
                   width_m: float = COMB_WIDTH_M, hair_layer_m: float = HAIR_LAYER_M) -> ForceEstimate:
    """The peak force (N) on a comb of `width_m` along the stroke's comb poses (P, 4, 4), base frame."""
    depth = tip_depths(poses, depth_mm, K, T_base_cam, width_m)
    # A tip far deeper than the whole layer has another surface between it and the camera (a strand
    # sticking out, an ear): that depth says nothing about the hair at the tip.
    judged = np.where(np.isfinite(depth) & (depth < hair_layer_m + OCCLUDED_M), depth, np.nan)
    typical = np.full(len(depth), -1.0)  # a pose with no tip judged counts as out of the hair
    seen = np.isfinite(judged).any(axis=1)
    typical[seen] = np.nanmedian(judged[seen], axis=1)  # the median: one odd tip does not set the force
    force = tip_force_n(typical, hair_layer_m)
    pose = int(np.argmax(force)) if len(force) else 0
    return ForceEstimate(float(force[pose]) if len(force) else 0.0, pose, depth)
