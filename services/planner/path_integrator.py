"""Strokes along the hair: the paper's Algorithm 3 ("Calculate Path"), made safe, and extended.

Algorithm 3 steps p_{t+1} = p_t + k (cos theta(p_t), sin theta(p_t)) while p_t is in the hair.
theta is defined modulo pi, so taken literally the step can point backwards and the path zigzags
on the spot; here each step's direction is the sign of (cos, sin) that agrees with the heading.

Beyond the paper:
- `straightness` s in [0, 1]: the heading is low-passed, h <- normalise(s h + (1 - s) d), d the
  flow direction. 0 is the paper's path; towards 1 the stroke keeps its direction through waves;
  1 is a straight line along the flow at the start, until the hair's edge turns it. The low-pass
  lags where the flow bends, and the lag used to carry strokes off the hair's side early (on 18
  eval-paths renders, s = 0.8 strokes were 4.5 px shorter than the plain ones): where the
  low-passed step would leave the hair and the flow's own step would not, the flow's step is
  taken. The hair's edge wins over straightness.
- `integrator`: "euler" samples theta at the nearest pixel, as the paper does; "rk2" (midpoint)
  and "rk4" sample bilinearly and take higher-order steps, so they follow curved flow closely.
Sampling interpolates doubled-angle vectors coherence * (cos 2 theta, sin 2 theta), zero outside
the hair: orientations modulo pi average correctly that way, and the vector's length is the
field's confidence there. Those vectors are first averaged over the hair with a Gaussian of
`FLOW_SMOOTHING_PX`, the paper's step k: a step of k pixels cannot follow the field's detail on a
shorter scale, and reading one pixel per step aliased that detail into turns. On 18 eval-paths
renders, single-pixel samples stopped 93 of 144 strokes on the 45 deg turn bound, the estimate
34 deg off the truth at the stop while the true flow turned 15 deg (medians); averaged at k, 12
did, and the strokes followed the true flow better (ALGORITHMS.md).

Pixel coordinates (x right, y down), a pixel's centre at integer (x, y); angles in radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import cv2
import numpy as np

from services.planner.structure_tensor import OrientationField

INTEGRATORS = ("euler", "rk2", "rk4")
FLOW_SMOOTHING_PX = 6.0  # Gaussian sigma of the flow field's averaging: the paper's step k


class StopReason(str, Enum):
    """Why a traced path ends (the step that would break the rule is not taken)."""

    LEFT_HAIR = "left_hair"  # the next point is outside the hair mask
    LEFT_IMAGE = "left_image"  # the next point is outside the image
    MAX_LENGTH = "max_length"  # the path reached max_length_px
    SHARP_TURN = "sharp_turn"  # the heading would turn by more than max_turn_rad in one step
    STALLED = "stalled"  # the field's confidence here is below min_confidence


@dataclass(frozen=True)
class PathParams:
    """step_px: k of Algorithm 3 (paper: 6). max_turn_rad: per step. See the module docstring."""

    step_px: float = 6.0
    max_length_px: float = 600.0
    max_turn_rad: float = math.pi / 4
    straightness: float = 0.0
    integrator: str = "euler"
    min_confidence: float = 0.05

    def __post_init__(self) -> None:
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {INTEGRATORS}, got {self.integrator!r}")
        if not 0.0 <= self.straightness <= 1.0:
            raise ValueError(f"straightness must be in [0, 1], got {self.straightness}")
        if self.step_px <= 0 or self.max_length_px <= 0 or self.max_turn_rad <= 0:
            raise ValueError("step_px, max_length_px and max_turn_rad must be positive")


@dataclass(frozen=True)
class FlowField:
    """What the integrator samples: c2, s2 = coherence * (cos 2 theta, sin 2 theta), 0 off the hair.

    All (H, W): c2, s2 float32; mask bool (True = hair).
    """

    c2: np.ndarray
    s2: np.ndarray
    mask: np.ndarray

    @classmethod
    def from_orientation(
        cls, field: OrientationField, mask: np.ndarray, smoothing_px: float = FLOW_SMOOTHING_PX
    ) -> FlowField:
        """The doubled-angle field on the hair, averaged over the hair with a Gaussian of sigma
        `smoothing_px` (0: none). The average is normalised by the hair's share of the window, so
        the background neither turns nor weakens the field at the hair's edge."""
        hair = np.asarray(mask, bool)
        c2, s2 = np.zeros(hair.shape, np.float32), np.zeros(hair.shape, np.float32)
        rows, cols = np.flatnonzero(hair.any(axis=1)), np.flatnonzero(hair.any(axis=0))
        if len(rows) == 0:
            return cls(c2=c2, s2=s2, mask=hair)
        # Only the hair's bounding box (and the blur's reach, 4 sigma in OpenCV) is ever non-zero.
        pad = math.ceil(4 * smoothing_px)
        box = (slice(max(rows[0] - pad, 0), rows[-1] + pad + 1), slice(max(cols[0] - pad, 0), cols[-1] + pad + 1))
        inside = hair[box].astype(np.float32)
        c, s = cv2.polarToCart(field.coherence[box] * inside, 2.0 * field.theta[box])
        if smoothing_px > 0:
            share = cv2.GaussianBlur(inside, (0, 0), smoothing_px)
            norm = np.divide(inside, share, out=np.zeros_like(share), where=share > 1e-6)
            c = cv2.GaussianBlur(c, (0, 0), smoothing_px) * norm
            s = cv2.GaussianBlur(s, (0, 0), smoothing_px) * norm
        c2[box], s2[box] = c, s
        return cls(c2=c2, s2=s2, mask=hair)

    def theta(self) -> np.ndarray:
        """The orientation the integrator follows, radians in [0, pi); 0 where it has none."""
        return np.mod(0.5 * np.arctan2(self.s2, self.c2), np.pi)

    @property
    def shape(self) -> tuple[int, int]:
        return self.mask.shape  # type: ignore[return-value]


@dataclass(frozen=True)
class TracedPath:
    """points: (N, 2) float64 (x, y) pixels, the start first; stop_reason: why it ends."""

    points: np.ndarray
    stop_reason: StopReason


class _Sampler:
    """Flow direction (unit, sign free) and confidence at sub-pixel points of one FlowField."""

    def __init__(self, flow: FlowField, bilinear: bool) -> None:
        # memoryviews of the flat arrays: indexing them yields Python floats, ~3x faster than
        # ndarray.item in this per-step loop.
        self.c2 = memoryview(np.ascontiguousarray(flow.c2, np.float32).reshape(-1))
        self.s2 = memoryview(np.ascontiguousarray(flow.s2, np.float32).reshape(-1))
        self.mask = memoryview(np.ascontiguousarray(flow.mask).view(np.uint8).reshape(-1))
        self.h, self.w = flow.shape
        self.bilinear = bilinear

    def inside(self, x: float, y: float) -> bool:
        return -0.5 <= x < self.w - 0.5 and -0.5 <= y < self.h - 0.5

    def in_hair(self, x: float, y: float) -> bool:
        return self.mask[int(round(y)) * self.w + int(round(x))] != 0

    def direction(self, x: float, y: float, like: tuple[float, float]) -> tuple[float, float, float]:
        """(dx, dy, confidence): the flow direction at (x, y) with the sign that agrees with `like`."""
        w, c2, s2 = self.w, self.c2, self.s2
        if self.bilinear:  # clamped to the image; written out inline: this is the hot loop
            x = 0.0 if x < 0.0 else (w - 1.0 if x > w - 1.0 else x)
            y = 0.0 if y < 0.0 else (self.h - 1.0 if y > self.h - 1.0 else y)
            j, i = int(x), int(y)
            j = w - 2 if j > w - 2 else j
            i = self.h - 2 if i > self.h - 2 else i
            fx, fy = x - j, y - i
            a, b = i * w + j, (i + 1) * w + j
            top = c2[a] + fx * (c2[a + 1] - c2[a])
            c = top + fy * (c2[b] + fx * (c2[b + 1] - c2[b]) - top)
            top = s2[a] + fx * (s2[a + 1] - s2[a])
            s = top + fy * (s2[b] + fx * (s2[b + 1] - s2[b]) - top)
        else:
            idx = int(round(y)) * w + int(round(x))
            c, s = c2[idx], s2[idx]
        conf = math.hypot(c, s)
        if conf == 0.0:
            return like[0], like[1], 0.0
        cos2 = c / conf
        dx = math.sqrt(max(0.0, 0.5 * (1.0 + cos2)))
        dy = math.copysign(math.sqrt(max(0.0, 0.5 * (1.0 - cos2))), s)
        if dx * like[0] + dy * like[1] < 0.0:
            dx, dy = -dx, -dy
        return dx, dy, conf


def _step_direction(
    sampler: _Sampler, x: float, y: float, heading: tuple[float, float], k: float, integrator: str
) -> tuple[float, float, float]:
    """Unit direction of the next step of length k, and the confidence at (x, y)."""
    d1x, d1y, conf = sampler.direction(x, y, heading)
    if integrator == "euler":
        return d1x, d1y, conf
    h = 0.5 * k
    d2x, d2y, _ = sampler.direction(x + h * d1x, y + h * d1y, (d1x, d1y))
    if integrator == "rk2":
        return d2x, d2y, conf
    d3x, d3y, _ = sampler.direction(x + h * d2x, y + h * d2y, (d2x, d2y))
    d4x, d4y, _ = sampler.direction(x + k * d3x, y + k * d3y, (d3x, d3y))
    sx, sy = d1x + 2 * d2x + 2 * d3x + d4x, d1y + 2 * d2y + 2 * d3y + d4y
    norm = math.hypot(sx, sy)
    return (sx / norm, sy / norm, conf) if norm > 0 else (d1x, d1y, conf)


def initial_direction(
    flow: FlowField,
    start: tuple[float, float],
    crown: tuple[float, float] | None = None,
    bilinear: bool = False,
) -> tuple[float, float]:
    """The flow direction at `start` whose sign points away from `crown` (pixel), or down the image.

    Without a crown the reference is image-down (0, 1); where the flow is exactly horizontal the
    direction is +x. Raises ValueError where the field has no direction at the start.
    """
    sampler = _Sampler(flow, bilinear)
    if crown is None:
        ref = (0.0, 1.0)
    else:
        ref = (start[0] - crown[0], start[1] - crown[1])
        if ref == (0.0, 0.0):
            ref = (0.0, 1.0)
    dx, dy, conf = sampler.direction(start[0], start[1], ref)
    if conf == 0.0:
        raise ValueError(f"the orientation field has no direction at {start}")
    if dx * ref[0] + dy * ref[1] == 0.0 and dx < 0.0:
        dx, dy = -dx, -dy  # tie: flow perpendicular to the reference
    return dx, dy


def trace_path(
    flow: FlowField,
    start: tuple[float, float],
    params: PathParams = PathParams(),
    flip: bool = False,
    crown: tuple[float, float] | None = None,
) -> TracedPath:
    """Trace a stroke from `start` (x, y) px; the start must lie in the image and in the hair.

    flip: go the other way along the flow from the start (see initial_direction for the default).
    """
    bilinear = params.integrator != "euler"
    sampler = _Sampler(flow, bilinear)
    x, y = float(start[0]), float(start[1])
    if not sampler.inside(x, y) or not sampler.in_hair(x, y):
        raise ValueError(f"start {start} is not on the hair")
    points = [(x, y)]
    try:
        hx, hy = initial_direction(flow, (x, y), crown, bilinear)
    except ValueError:
        return TracedPath(np.array(points), StopReason.STALLED)
    if flip:
        hx, hy = -hx, -hy
    k, s = params.step_px, params.straightness
    cos_max_turn = math.cos(params.max_turn_rad)
    length = 0.0
    while True:
        dx, dy, conf = _step_direction(sampler, x, y, (hx, hy), k, params.integrator)
        if conf < params.min_confidence:
            reason = StopReason.STALLED
            break
        fx, fy = dx, dy  # the flow's own direction
        if s > 0.0:  # low-pass the heading; the flow only pulls it by (1 - s) per step
            dx, dy = s * hx + (1.0 - s) * dx, s * hy + (1.0 - s) * dy
            norm = math.hypot(dx, dy)
            dx, dy = dx / norm, dy / norm
        if len(points) > 1 and dx * hx + dy * hy < cos_max_turn:
            reason = StopReason.SHARP_TURN
            break
        nx, ny = x + k * dx, y + k * dy
        if s > 0.0 and sampler.inside(nx, ny) and not sampler.in_hair(nx, ny):
            # The low-passed heading lags the flow where it bends and would carry the stroke off
            # the hair: the hair's edge wins over straightness, the flow's own step is taken.
            gx, gy = x + k * fx, y + k * fy
            turn_ok = len(points) == 1 or fx * hx + fy * hy >= cos_max_turn
            if turn_ok and sampler.inside(gx, gy) and sampler.in_hair(gx, gy):
                dx, dy, nx, ny = fx, fy, gx, gy
        if not sampler.inside(nx, ny):
            reason = StopReason.LEFT_IMAGE
            break
        if not sampler.in_hair(nx, ny):
            reason = StopReason.LEFT_HAIR
            break
        x, y, hx, hy = nx, ny, dx, dy
        points.append((x, y))
        length += k
        if length >= params.max_length_px - 1e-9:
            reason = StopReason.MAX_LENGTH
            break
    return TracedPath(np.array(points, dtype=np.float64), reason)
