"""Objective measures of combing paths against ground truth (the `eval-paths` study).

Per stroke: flow alignment (mean |cos| between the path's tangent and the true hair orientation
along it), arc length in pixels and, where depth exists, in metres (along the hair's surface,
`hair_surface`), and straightness (chord / arc).
Per frame and method: coverage (the share of hair pixels within a comb half-width of any of the
frame's strokes), the share of start points that gave no stroke, and planning times.

Tangents are taken on the path resampled at a fixed arc-length spacing, the same for every method,
so a path made of many short lattice steps (the mesh baseline) and one of 6 px steps (Algorithm 3)
are judged at the same scale. Pixel coordinates (x right, y down); orientation in radians [0, pi)
in image axes, NaN off the hair; depth in metres, 0 or NaN = none; K the 3x3 intrinsics.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

TANGENT_SPACING_PX = 6.0  # the paper's step k: the scale the image-based path is defined at


def arc_length_px(points: np.ndarray) -> float:
    """Polyline length of (N, 2) points, pixels."""
    return float(np.sum(np.linalg.norm(np.diff(np.asarray(points, float), axis=0), axis=1)))


def resample(points: np.ndarray, spacing_px: float) -> np.ndarray:
    """(M, 2) points every `spacing_px` of arc length from the first point (the last one kept)."""
    points = np.asarray(points, float)
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    keep = np.concatenate([[True], seg > 0])  # repeated points have no direction
    points, cum = points[keep], np.concatenate([[0.0], np.cumsum(seg[seg > 0])])
    if len(points) < 2:
        return points
    s = np.arange(0.0, cum[-1], spacing_px)
    if cum[-1] - s[-1] > 1e-9:
        s = np.append(s, cum[-1])
    return np.column_stack([np.interp(s, cum, points[:, 0]), np.interp(s, cum, points[:, 1])])


def _pixel_values(image: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Nearest-pixel values of `image` at (M, 2) points; NaN outside the image."""
    h, w = image.shape[:2]
    col, row = np.rint(xy[:, 0]).astype(int), np.rint(xy[:, 1]).astype(int)
    inside = (col >= 0) & (col < w) & (row >= 0) & (row < h)
    out = np.full(len(xy), np.nan)
    out[inside] = image[row[inside], col[inside]]
    return out


def flow_alignment(points: np.ndarray, orientation: np.ndarray, spacing_px: float = TANGENT_SPACING_PX) -> float:
    """Mean |cos| between the path's tangent and the true orientation at each tangent's midpoint.

    1 along the flow, 0 across it; tangents whose midpoint has no orientation (off the hair) are
    left out. NaN when none is left (or the path has no length).
    """
    p = resample(points, spacing_px)
    if len(p) < 2:
        return math.nan
    d = np.diff(p, axis=0)
    theta = _pixel_values(orientation, 0.5 * (p[1:] + p[:-1]))
    ok = np.isfinite(theta)
    if not ok.any():
        return math.nan
    cos = np.abs(np.cos(np.arctan2(d[ok, 1], d[ok, 0]) - theta[ok]))
    return float(np.average(cos, weights=np.linalg.norm(d[ok], axis=1)))


def arc_length_m(
    points: np.ndarray, depth_m: np.ndarray, k: np.ndarray, mask: np.ndarray | None = None, spacing_px: float = 2.0
) -> float:
    """3D length (m) of the surface curve under the pixel path: the path resampled every
    `spacing_px`, back-projected through `depth_m`. Samples without depth, or off `mask` (a step
    between two hair pixels may cross a gap onto the room behind), are bridged by the chord between
    their neighbours. NaN with fewer than two samples left."""
    return float(cumulative_arc_length_m(points, depth_m, k, mask, spacing_px)[-1])


def cumulative_arc_length_m(
    points: np.ndarray, depth_m: np.ndarray, k: np.ndarray, mask: np.ndarray | None = None, spacing_px: float = 2.0
) -> np.ndarray:
    """arc_length_m from the first of the (N, 2) `points` up to each of them, (N,) metres; all NaN
    with fewer than two samples left."""
    points = np.asarray(points, float)
    at = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])  # px
    p = resample(points, spacing_px)
    s = np.concatenate([np.arange(0.0, at[-1], spacing_px), [at[-1]]])[: len(p)]  # p's arc positions
    # Sample first, convert after: converting the whole image cost ~1 ms per stroke.
    z = _pixel_values(np.asarray(depth_m), p) if len(p) else np.zeros(0)
    ok = np.isfinite(z) & (z > 0)
    if mask is not None and len(p):
        ok &= _pixel_values(np.asarray(mask), p) == 1.0
    if ok.sum() < 2:
        return np.full(len(points), math.nan)
    fx, fy, cx, cy = k[0][0], k[1][1], k[0][2], k[1][2]
    p, z, s = p[ok], z[ok], s[ok]
    xyz = np.column_stack([(p[:, 0] - cx) * z / fx, (p[:, 1] - cy) * z / fy, z])
    along = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xyz, axis=0), axis=1))])
    return np.interp(at, s, along)


def hair_surface(depth_m: np.ndarray, mask: np.ndarray, sigma_px: float = 4.0) -> np.ndarray:
    """The depth of the hair's surface: depth averaged over hair pixels with a Gaussian window,
    0 off the mask. A comb rides the surface, not each strand: strand-scale depth steps (millimetres
    from one pixel to the next) would otherwise add up along a path (on a rendered long-hair frame
    they made a 318 px stroke 0.77 m long instead of about 0.5 m)."""
    hair = np.asarray(mask, bool)
    depth = np.where(hair & np.isfinite(depth_m) & (depth_m > 0), depth_m, 0.0).astype(np.float32)
    weight = (depth > 0).astype(np.float32)
    num = cv2.GaussianBlur(depth, (0, 0), sigma_px)
    den = cv2.GaussianBlur(weight, (0, 0), sigma_px)
    return np.where(hair & (den > 1e-3), num / np.maximum(den, 1e-6), 0.0).astype(np.float32)


def orientation_error_deg(estimate: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Angle between two orientation fields modulo pi, degrees in [0, 90]; NaN where either is NaN."""
    d = np.abs(np.asarray(estimate, float) - np.asarray(truth, float)) % np.pi
    return np.degrees(np.minimum(d, np.pi - d))


def straightness(points: np.ndarray) -> float:
    """Chord / arc length: 1 for a straight segment, towards 0 for a path that winds; NaN if no length."""
    arc = arc_length_px(points)
    if arc <= 0:
        return math.nan
    p = np.asarray(points, float)
    return float(np.linalg.norm(p[-1] - p[0]) / arc)


def coverage(paths: Sequence[np.ndarray], mask: np.ndarray, half_width_px: float) -> float:
    """Share of the mask's pixels within `half_width_px` of any path (a comb's swath); 0 if no path."""
    hair = np.asarray(mask, bool)
    if not hair.any():
        raise ValueError("coverage of an empty hair mask is undefined")
    drawn = np.full(hair.shape, 255, np.uint8)
    for p in paths:
        if len(p):
            pts = np.rint(np.asarray(p, float)).astype(np.int32).reshape(-1, 1, 2)
            cv2.polylines(drawn, [pts], False, 0, 1)  # zero = on a path (1 px, 8-connected)
    if drawn.all():
        return 0.0
    distance = cv2.distanceTransform(drawn, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    return float(np.mean(distance[hair] <= half_width_px))


@dataclass(frozen=True)
class StrokeScore:
    """One planned stroke's measures (see the module docstring); time_ms its planning call."""

    flow_alignment: float
    length_px: float
    length_m: float
    straightness: float
    time_ms: float
    stop_reason: str


def score_stroke(
    points: np.ndarray, orientation: np.ndarray, depth_m: np.ndarray | None, k: np.ndarray | None,
    time_ms: float, stop_reason: str,
) -> StrokeScore:  # fmt: skip
    """All per-stroke measures of one path; length_m is NaN without depth. The hair is where the
    orientation is defined (it is NaN off the hair)."""
    on_hair = np.isfinite(orientation)
    return StrokeScore(
        flow_alignment=flow_alignment(points, orientation),
        length_px=arc_length_px(points),
        length_m=math.nan if depth_m is None or k is None else arc_length_m(points, depth_m, k, on_hair),
        straightness=straightness(points),
        time_ms=time_ms,
        stop_reason=stop_reason,
    )


@dataclass(frozen=True)
class FrameScore:
    """One method on one frame: its strokes' measures, how many starts failed, the coverage."""

    starts: int
    failed: int
    coverage: float
    strokes: tuple[StrokeScore, ...]

    @property
    def failed_share(self) -> float:
        return self.failed / self.starts if self.starts else math.nan


def score_frame(
    paths: Sequence[np.ndarray | None], scores: Sequence[StrokeScore | None], mask: np.ndarray, half_width_px: float
) -> FrameScore:
    """Combine one method's results for every start of a frame; None marks a failed start."""
    if len(paths) != len(scores):
        raise ValueError("one score per path (None for a failed start)")
    ok = [p for p in paths if p is not None]
    return FrameScore(
        starts=len(paths),
        failed=len(paths) - len(ok),
        coverage=coverage(ok, mask, half_width_px),
        strokes=tuple(s for s in scores if s is not None),
    )
