"""Synthetic hair images with exact orientation ground truth (for the planner's tests and
studies, not production code).

Strands are integrated through a smooth direction field theta(x, y) and rasterised as thin lines,
so every strand pixel's true orientation is the field's value there. Conventions are the
system's: theta in [0, pi) radians in image coordinates, direction (cos, sin) in (x right, y down).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np

ThetaFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class SyntheticHair:
    grey: np.ndarray  # (H, W) uint8
    theta: np.ndarray  # (H, W) float64 true orientation in [0, pi) at every pixel
    strands: np.ndarray  # (H, W) bool, pixels a strand passes through


def wavy_field(base: float = np.pi / 2, amplitude: float = 0.5, wavelength: float = 120.0) -> ThetaFn:
    """Hair falling at angle `base` (rad) with sideways waves of `amplitude` rad every `wavelength` px."""

    def theta(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return np.mod(base + amplitude * np.sin(2 * np.pi * y / wavelength + 0.01 * x), np.pi)

    return theta


def swirl_field(cx: float, cy: float) -> ThetaFn:
    """Concentric circles around (cx, cy): the tangent of the circle through each pixel."""

    def theta(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return np.mod(np.arctan2(y - cy, x - cx) + np.pi / 2, np.pi)

    return theta


def draw_hair(
    theta_fn: ThetaFn,
    shape: tuple[int, int] = (480, 640),
    n_strands: int = 2500,
    noise: float = 6.0,
    seed: int = 0,
) -> SyntheticHair:
    """Rasterise `n_strands` strands of random length and brightness that follow `theta_fn`."""
    h, w = shape
    rng = np.random.default_rng(seed)
    canvas = np.full(shape, 60.0, np.float32)
    strands = np.zeros(shape, np.uint8)
    step = 1.5  # px per integration step: fine enough that a strand stays on its field line
    max_steps = 160
    p = rng.uniform([0, 0], [w, h], size=(n_strands, 2))
    heading = np.zeros_like(p)
    paths = np.empty((max_steps + 1, n_strands, 2))
    paths[0] = p
    for i in range(max_steps):  # all strands advance together
        t = theta_fn(p[:, 0], p[:, 1])
        d = np.stack([np.cos(t), np.sin(t)], axis=1)
        d[np.sum(d * heading, axis=1) < 0] *= -1  # defined modulo pi: keep going the same way
        heading = d
        p = p + step * d
        paths[i + 1] = p
    lengths = rng.integers(30, max_steps + 1, n_strands)
    values = rng.uniform(90, 230, n_strands)
    fixed = np.round(paths * 16).astype(np.int32)
    for j in range(n_strands):
        poly = np.ascontiguousarray(fixed[: lengths[j] + 1, j]).reshape(-1, 1, 2)
        cv2.polylines(canvas, [poly], False, float(values[j]), 1, cv2.LINE_AA, shift=4)
        cv2.polylines(strands, [poly], False, 1, 1, cv2.LINE_8, shift=4)
    canvas += rng.normal(0.0, noise, shape).astype(np.float32)
    grey = np.clip(canvas, 0, 255).astype(np.uint8)
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float64)
    return SyntheticHair(grey=grey, theta=theta_fn(xs, ys), strands=strands.astype(bool))


def angle_error(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Absolute difference of two orientation fields modulo pi, in [0, pi/2] radians."""
    d = np.mod(a - b, np.pi)
    return np.minimum(d, np.pi - d)
