"""Comb poses along a stroke (the paper's trajectory generation, task-space part).

For every path point: the teeth (tool z) point into the hair, opposite the hair-plane normal h;
tool y follows the path tangent projected onto the hair plane; x = y cross z. The tangent is the
centred difference of the neighbours (one-sided at the ends), in the direction of travel:

    d = p[t+1] - p[t-1],   y = (d - (d . h) h) / |d - (d . h) h|,   with |h| = 1.

The paper's formula divides d . h by |h| instead of projecting with the unit normal, and never
normalises y; both matter as soon as |h| != 1 or the path leaves the plane. Its sign,
p[t-1] - p[t+1], would point the frame backwards along the path; we follow the direction of travel.

The teeth tips sit `comb_depth_m` below the surface along -h. Before the stroke the comb comes
straight down along -h from `approach_offset_m` above the first point, and after it leaves along
+h to `retreat_offset_m` above the last point; both lines are sampled every `line_step_m` so that
IK and timing follow them as straight lines rather than joint-space arcs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.trajectory.depth_lookup import back_project, lookup_depth, smooth_along_path, to_base
from services.trajectory.hair_plane import HairPlane


@dataclass(frozen=True, kw_only=True)
class StrokeGeometry:
    """How the comb meets the hair (metres, pixels)."""

    comb_depth_m: float = 0.01
    approach_offset_m: float = 0.05
    retreat_offset_m: float = 0.05
    line_step_m: float = 0.005
    smoothing_points: int = 5  # moving average over this many path points (1 = none)
    window_radius_px: int = 1
    max_hole_radius_px: int = 8

    def __post_init__(self) -> None:
        if self.comb_depth_m < 0 or self.approach_offset_m <= 0 or self.retreat_offset_m <= 0:
            raise ValueError("StrokeGeometry: comb depth must be >= 0 and approach/retreat offsets > 0")
        if self.line_step_m <= 0 or self.smoothing_points < 1:
            raise ValueError("StrokeGeometry: line_step_m must be > 0 and smoothing_points >= 1")


@dataclass(frozen=True)
class CombPoses:
    """Tool poses (M, 4, 4) in the base frame: approach line, then the stroke, then the retreat line."""

    poses: np.ndarray
    stroke: slice  # where the stroke's poses (one per path pixel) lie in `poses`
    surface_points: np.ndarray  # (N, 3) hair surface under each path pixel, base frame, m
    filled: np.ndarray  # (N,) bool: depth came from a neighbour farther than the first window


def stroke_rotations(points: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Rotations (N, 3, 3) with columns x, y, z: z = -normal, y = projected path tangent."""
    if len(points) < 2:
        raise ValueError("a stroke needs at least 2 points")
    normal = normal / np.linalg.norm(normal)
    padded = np.vstack([points[:1], points, points[-1:]])
    d = padded[2:] - padded[:-2]  # centred difference inside, one-sided at the ends
    in_plane = d - (d @ normal)[:, None] * normal
    length = np.linalg.norm(in_plane, axis=1)
    ok = length > 1e-9
    if not ok.any():
        raise ValueError("the path has no extent along the hair plane (all points coincide)")
    # A repeated point has no tangent of its own: take the nearest neighbour's.
    nearest = np.flatnonzero(ok)[np.argmin(np.abs(np.arange(len(d))[:, None] - np.flatnonzero(ok)[None]), axis=1)]
    y = in_plane[nearest] / length[nearest][:, None]
    z = np.broadcast_to(-normal, y.shape)
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=-1)


def _line(start: np.ndarray, end: np.ndarray, step: float) -> np.ndarray:
    """Points from start toward end, spaced at most `step`, start included, end excluded."""
    count = max(1, int(np.ceil(np.linalg.norm(end - start) / step)))
    return start + (end - start) * (np.arange(count) / count)[:, None]


def comb_poses(
    pixels: np.ndarray,
    depth_mm: np.ndarray,
    K: np.ndarray,
    T_base_cam: np.ndarray,
    plane: HairPlane,
    geometry: StrokeGeometry | None = None,
) -> CombPoses:
    """Poses for a path of pixels (N, 2) (x right, y down) over a depth image (uint16 mm)."""
    geometry = geometry or StrokeGeometry()
    pixels = np.asarray(pixels, dtype=np.float64)
    z, filled = lookup_depth(depth_mm, pixels, geometry.window_radius_px, geometry.max_hole_radius_px)
    surface = smooth_along_path(to_base(back_project(pixels, z, K), T_base_cam), geometry.smoothing_points)
    _, normal = plane.in_base(T_base_cam)
    rotations = stroke_rotations(surface, normal)
    tips = surface - geometry.comb_depth_m * normal
    approach = _line(surface[0] + geometry.approach_offset_m * normal, tips[0], geometry.line_step_m)
    retreat = _line(surface[-1] + geometry.retreat_offset_m * normal, tips[-1], geometry.line_step_m)[::-1]
    positions = np.vstack([approach, tips, retreat])
    R = np.concatenate([np.repeat(rotations[:1], len(approach), 0), rotations, np.repeat(rotations[-1:], len(retreat), 0)])
    poses = np.tile(np.eye(4), (len(positions), 1, 1))
    poses[:, :3, :3] = R
    poses[:, :3, 3] = positions
    return CombPoses(poses, slice(len(approach), len(approach) + len(tips)), surface, filled)


def turned_half(poses: np.ndarray) -> np.ndarray:
    """The same poses turned by pi about tool z: the comb's other face leads, teeth unchanged.

    A comb is symmetric about its teeth axis, so both frames comb the same stroke; the arm may
    reach one and not the other.
    """
    turned = np.array(poses, dtype=np.float64)
    turned[..., :3, 0] *= -1.0
    turned[..., :3, 1] *= -1.0
    return turned
