"""The Kinect v1 depth sensor model: what a structured-light sensor does to a perfect depth image.

- Lateral resolution: the correlation window smooths depth (5x5 median).
- Axial noise grows with distance: sigma(z) = 1.2 mm + 1.9 mm * (z - 0.4 m)^2 / m^2
  (Nguyen, Izadi, Lovell 2012, for surfaces facing the sensor).
- Quantisation: depth comes from disparity in 1/8 pixel steps, z = f b 8 / d, so steps grow as
  z^2 (about 1.8 mm at 0.8 m).
- Holes: the projector, 7.5 cm to the right of the IR camera, casts shadows on the left of
  foreground edges; grazing surfaces, depth edges and dark hair (low IR return) drop out, the last
  at random from frame to frame; no depth nearer than 0.4 m or beyond 4 m.
"""

from __future__ import annotations

import cv2
import numpy as np

IR_FOCAL_PX = 580.0
BASELINE_M = 0.075
DISPARITY_STEPS_PER_PX = 8
_FB = IR_FOCAL_PX * BASELINE_M * DISPARITY_STEPS_PER_PX
MIN_M, MAX_M = 0.4, 4.0


def axial_sigma_m(z_m: np.ndarray) -> np.ndarray:
    """Standard deviation of depth noise (m) at depth z (m)."""
    d = z_m - np.float32(0.4)
    return np.float32(0.0012) + np.float32(0.0019) * d * d


def quantise_m(z_m: np.ndarray) -> np.ndarray:
    """Depth after rounding to the sensor's disparity steps."""
    d = np.maximum(np.rint(np.float32(_FB) / np.maximum(z_m, np.float32(1e-3))), np.float32(1.0))
    return (np.float32(_FB) / d).astype(np.float32)


def projector_shadow(z_m: np.ndarray, fx: float, reach_px: int | None = None) -> np.ndarray:
    """Pixels (bool) the projector cannot light because something nearer is in the way.

    A point at column x, depth z lands at projector column x - fx b / z. A pixel is shadowed when
    a pixel up to `reach_px` to its right lands at or left of it there: a running minimum, done as
    a one-row erosion. No shadow is longer than fx b (1 / z_min - 1 / z_max) (88 px for 0.4 m
    against 4 m), which is the default reach: exact, and the erosion's cost grows with it."""
    x = np.arange(z_m.shape[1], dtype=np.float32)[None, :]
    depth = np.maximum(z_m, np.float32(1e-3))
    if reach_px is None:
        longest = fx * BASELINE_M * (1.0 / float(depth.min()) - 1.0 / float(depth.max()))
        reach_px = min(int(np.ceil(longest)) + 2, z_m.shape[1])  # + 2: float32 rounding, never short
    xp = np.divide(np.float32(fx * BASELINE_M), depth, out=depth)  # in place: a live frame's budget is ~30 ms
    np.subtract(x, xp, out=xp)
    right_min = cv2.erode(xp, np.ones((1, reach_px), np.uint8), anchor=(0, 0))  # min over [x, x + reach)
    blocked = np.zeros(xp.shape, dtype=bool)
    blocked[:, :-1] = xp[:, :-1] >= right_min[:, 1:] + np.float32(0.5)
    return blocked


def kinect_depth_mm(
    clean_m: np.ndarray, dropout: np.ndarray, fx: float, normal: np.ndarray, uniform: np.ndarray
) -> np.ndarray:
    """One noisy Kinect v1 depth frame (uint16 mm, 0 = no depth) from clean depth (float32 m, inf or
    0 where nothing). dropout (H, W): each pixel's chance of returning nothing this frame; normal,
    uniform (H, W) float32: this frame's standard-normal and uniform [0, 1) random fields."""
    # In place where it can be, with each step's float32 arithmetic in the order of the formulas
    # above (axial_sigma_m, quantise_m): the camera renders this 30 times a second.
    valid = np.isfinite(clean_m) & (clean_m > 0)
    z = np.where(valid, clean_m, np.float32(10.0)).astype(np.float32, copy=False)
    scratch = np.multiply(z, np.float32(1000.0))
    sensed = cv2.medianBlur(np.minimum(scratch, 65535, out=scratch).astype(np.uint16), 5).astype(np.float32)
    sensed *= np.float32(1e-3)
    sigma = np.subtract(sensed, np.float32(0.4), out=scratch)  # axial_sigma_m(sensed), then x normal
    sigma_d = np.multiply(sigma, np.float32(0.0019))
    sigma_d *= sigma
    sigma_d += np.float32(0.0012)
    sigma_d *= normal
    sensed += sigma_d
    steps = np.maximum(sensed, np.float32(1e-3), out=sigma_d)  # quantise_m(sensed)
    np.divide(np.float32(_FB), steps, out=steps)
    np.rint(steps, out=steps)
    np.maximum(steps, np.float32(1.0), out=steps)
    sensed = np.divide(np.float32(_FB), steps, out=sensed)
    kernel = np.ones((3, 3), np.uint8)
    edges = np.subtract(cv2.dilate(z, kernel), cv2.erode(z, kernel), out=scratch) > 0.04
    holes = projector_shadow(z, fx)
    holes |= uniform < np.maximum(dropout, np.float32(0.5) * edges)
    holes |= ~valid
    holes |= sensed < MIN_M
    holes |= sensed > MAX_M
    sensed *= np.float32(1000.0)
    sensed += np.float32(0.5)
    out = sensed.astype(np.uint16)
    out[holes] = 0
    return out
