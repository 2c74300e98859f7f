"""Comb poses along a stroke (the paper's trajectory generation, task-space part).

For every path point: the teeth (tool z) point into the hair, opposite the hair-plane normal h;
tool y follows the path tangent projected onto the hair plane; x = y cross z. The tangent is the
centred difference of the neighbours (one-sided at the ends), in the direction of travel:

    d = p[t+1] - p[t-1],   y = (d - (d . h) h) / |d - (d . h) h|,   with |h| = 1.

The paper's formula divides d . h by |h| instead of projecting with the unit normal, and never
normalises y; both matter as soon as |h| != 1 or the path leaves the plane. Its sign,
p[t-1] - p[t+1], would point the frame backwards along the path; we follow the direction of travel.

The teeth tips sit `comb_depth_m` below the surface along -h, or less where the hair is thin: with
a skull model (the skull keep-out of `limits`), a tip goes no deeper than `scalp_clearance_m` above
it. The camera sees the hair's top, never the scalp, so the model is what says how thick the hair
is: the simulated short hair is 1.6-2.9 cm over its scalp (median under a stroke), so teeth 1 cm
under the surface passed as little as 2 mm above the skin, and a head swaying by ~7 mm pressed
the skin into them (force stops up to 18 N, arm_jaco's sway study). Before the stroke the comb comes
straight down along -h from `approach_offset_m` above the first point, and after it leaves along
+h to `retreat_offset_m` above the last point; both lines are sampled every `line_step_m` so that
IK and timing follow them as straight lines rather than joint-space arcs. The stroke itself gets
interpolated poses wherever neighbouring path points are farther apart than `line_step_m` or turn
the comb by more than `turn_step_rad`: the arm moves linearly in joint space between IK
waypoints, and across a 10-degree turn of a sharply curving path that straight joint move
strayed ~1 cm from the comb's path (measured on the click study's paths).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.geometry import back_project, to_base
from common.hair_plane import HairPlane
from common.jaco import model as jm
from common.jaco.limits import SkullKeepOut
from services.trajectory.depth_lookup import lookup_depth, smooth_along_path


@dataclass(frozen=True, kw_only=True)
class StrokeGeometry:
    """How the comb meets the hair (metres, pixels)."""

    comb_depth_m: float = 0.01
    scalp_clearance_m: float = 0.01  # with a skull model: the tips stay this far above it
    approach_offset_m: float = 0.05
    retreat_offset_m: float = 0.05
    line_step_m: float = 0.005
    # The comb's direction follows the path's tangent over this much arc length either side: a
    # comb ~6 cm wide cannot follow bends of the path shorter than that, and following them made
    # the wrist joints turn ~50 rad per metre of stroke, which the timing must crawl through.
    tangent_half_window_m: float = 0.015
    turn_step_rad: float = float(np.radians(3.0))  # largest turn of the comb between neighbouring poses
    smoothing_points: int = 5  # moving average over this many path points (1 = none)
    window_radius_px: int = 1
    max_hole_radius_px: int = 8

    def __post_init__(self) -> None:
        if self.comb_depth_m < 0 or self.scalp_clearance_m < 0 or self.approach_offset_m <= 0 or self.retreat_offset_m <= 0:
            raise ValueError("StrokeGeometry: comb depth and scalp clearance must be >= 0, approach/retreat offsets > 0")
        if self.line_step_m <= 0 or self.smoothing_points < 1:
            raise ValueError("StrokeGeometry: line_step_m must be > 0 and smoothing_points >= 1")
        if self.turn_step_rad <= 0 or self.tangent_half_window_m < 0:
            raise ValueError("StrokeGeometry: turn_step_rad must be > 0 and tangent_half_window_m >= 0")


@dataclass(frozen=True)
class CombPoses:
    """Tool poses (M, 4, 4) in the base frame: approach line, then the stroke, then the retreat line."""

    poses: np.ndarray
    stroke: slice  # where the stroke's poses lie in `poses`: one per path pixel, plus interpolated ones
    surface_points: np.ndarray  # (N, 3) hair surface under each path pixel, base frame, m
    filled: np.ndarray  # (N,) bool: depth came from a neighbour farther than the first window


def stroke_rotations(points: np.ndarray, normal: np.ndarray, half_window_m: float = 0.0) -> np.ndarray:
    """Rotations (N, 3, 3) with columns x, y, z: z = -normal, y = projected path tangent.

    The tangent at point t is p[t+] - p[t-], where t+ is the first point at least `half_window_m`
    of arc length ahead (at least t + 1) and t- the last one at least as far behind (at most
    t - 1), clamped to the ends: the paper's centred difference when half_window_m = 0.
    """
    if len(points) < 2:
        raise ValueError("a stroke needs at least 2 points")
    normal = normal / np.linalg.norm(normal)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    index = np.arange(len(points))
    ahead = np.maximum(np.searchsorted(arc, arc + half_window_m, side="left"), index + 1)
    behind = np.minimum(np.searchsorted(arc, arc - half_window_m, side="right") - 1, index - 1)
    d = points[np.minimum(ahead, len(points) - 1)] - points[np.maximum(behind, 0)]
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


def _interpolate(positions: np.ndarray, rotations: np.ndarray, step_m: float, turn_rad: float) -> tuple[np.ndarray, np.ndarray]:
    """Poses (positions (N, 3), rotations (N, 3, 3)) with poses inserted between neighbours that are
    more than step_m apart or turn by more than turn_rad: positions linear, rotations about one axis."""
    turn = jm.rotation_error(rotations[1:], rotations[:-1])  # from each pose to the next, base axes
    counts = np.maximum(np.ceil(np.linalg.norm(np.diff(positions, axis=0), axis=1) / step_m),
                        np.ceil(np.linalg.norm(turn, axis=1) / turn_rad)).astype(int)
    counts = np.maximum(counts, 1)
    t = np.concatenate([np.arange(n) / n for n in counts])[:, None]
    start = np.repeat(np.arange(len(counts)), counts)
    inner_p = positions[start] + t * (positions[start + 1] - positions[start])
    inner_R = jm.rotation_from_vector(t * turn[start]) @ rotations[start]
    return np.vstack([inner_p, positions[-1:]]), np.concatenate([inner_R, rotations[-1:]])


def comb_poses(
    pixels: np.ndarray,
    depth_mm: np.ndarray,
    K: np.ndarray,
    T_base_cam: np.ndarray,
    plane: HairPlane,
    geometry: StrokeGeometry | None = None,
    skull: SkullKeepOut | None = None,
) -> CombPoses:
    """Poses for a path of pixels (N, 2) (x right, y down) over a depth image (uint16 mm);
    `skull` (base frame) caps the teeth's depth where the hair over it is thin."""
    geometry = geometry or StrokeGeometry()
    pixels = np.asarray(pixels, dtype=np.float64)
    z, filled = lookup_depth(depth_mm, pixels, geometry.window_radius_px, geometry.max_hole_radius_px)
    surface = smooth_along_path(to_base(back_project(pixels, z, K), T_base_cam), geometry.smoothing_points)
    _, normal = plane.in_base(T_base_cam)
    rotations = stroke_rotations(surface, normal, geometry.tangent_half_window_m)
    depth = np.full(len(surface), geometry.comb_depth_m)
    if skull is not None:  # intrusion < 0: how far the surface lies outside the skull model
        depth = np.clip(-skull.intrusion(surface) - geometry.scalp_clearance_m, 0.0, geometry.comb_depth_m)
    tips = surface - depth[:, None] * normal
    tips, rotations = _interpolate(tips, rotations, geometry.line_step_m, geometry.turn_step_rad)
    approach = _line(surface[0] + geometry.approach_offset_m * normal, tips[0], geometry.line_step_m)
    retreat = _line(surface[-1] + geometry.retreat_offset_m * normal, tips[-1], geometry.line_step_m)[::-1]
    positions = np.vstack([approach, tips, retreat])
    R = np.concatenate([np.repeat(rotations[:1], len(approach), 0), rotations, np.repeat(rotations[-1:], len(retreat), 0)])
    poses = np.tile(np.eye(4), (len(positions), 1, 1))
    poses[:, :3, :3] = R
    poses[:, :3, 3] = positions
    return CombPoses(poses, slice(len(approach), len(approach) + len(tips)), surface, filled)


def tilted(poses: np.ndarray, angle_rad: float) -> np.ndarray:
    """The same poses tilted by `angle_rad` about tool y, the stroke's direction: the teeth lean to
    one side of the stroke, the path and the sweep unchanged.

    The comb's pose need not be exact: a small tilt combs the same hair, and it is the freedom a
    task-space region gives the arm (Berenson et al., IJRR 2011) where the ideal pose is out of its
    reach or past a joint's limit."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    turn = np.array([[c, 0.0, s, 0.0], [0.0, 1.0, 0.0, 0.0], [-s, 0.0, c, 0.0], [0.0, 0.0, 0.0, 1.0]])
    return np.asarray(poses, dtype=np.float64) @ turn


def yawed(poses: np.ndarray, angle_rad: float) -> np.ndarray:
    """The same poses turned by `angle_rad` about tool z, the teeth: the comb held at an angle to
    the stroke, its row of teeth no longer square to the motion. It sweeps the same path with a
    swath cos(angle) as wide (0.94 at 20 degrees): the other freedom of the comb's task-space
    region, with `tilted`, and one a hand uses too."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    turn = np.array([[c, -s, 0.0, 0.0], [s, c, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
    return np.asarray(poses, dtype=np.float64) @ turn


def turned_half(poses: np.ndarray) -> np.ndarray:
    """The same poses turned by pi about tool z: the comb's other face leads, teeth unchanged.

    A comb is symmetric about its teeth axis, so both frames comb the same stroke; the arm may
    reach one and not the other.
    """
    turned = np.array(poses, dtype=np.float64)
    turned[..., :3, 0] *= -1.0
    turned[..., :3, 1] *= -1.0
    return turned
