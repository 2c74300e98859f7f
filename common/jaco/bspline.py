"""Uniform cubic B-spline through joint-space control points, with exact derivative bounds.

A cubic B-spline is C2: its second derivative is continuous and its third derivative is piecewise
constant, so a trajectory along it has bounded jerk. It approximates its control points rather
than interpolating them (deviation ~ h^2 |q''| / 6 for spacing h), which also smooths the
residual jitter of IK solutions. One phantom point is added at each end by linear extrapolation
(P_-1 = 2 P_0 - P_1): the curve then starts exactly on P_0 with the slope of the first span and
no curvature. (Repeating the end points instead would also start on P_0, but with zero slope, so
q'' would jump to ~|q'|/h there and dominate the bounds below.)
"""

from __future__ import annotations

import numpy as np

# Uniform cubic B-spline basis: value = [1, t, t^2, t^3] @ _BASIS @ [P_i, P_i+1, P_i+2, P_i+3].
_BASIS = np.array([[1.0, 4.0, 1.0, 0.0], [-3.0, 0.0, 3.0, 0.0], [3.0, -6.0, 3.0, 0.0], [-1.0, 3.0, -3.0, 1.0]]) / 6.0


class CubicBSpline:
    """q(u) for u in [0, length], control points (n, D) spaced `step` apart in u."""

    def __init__(self, control: np.ndarray, step: float):
        control = np.asarray(control, dtype=np.float64)
        if len(control) < 2:
            raise ValueError("a spline needs at least 2 control points")
        padded = np.vstack([2 * control[:1] - control[1:2], control, 2 * control[-1:] - control[-2:-1]])
        # Polynomial coefficients per segment: (segments, 4, D), rows for t^0..t^3, t in [0, 1).
        windows = np.stack([padded[i : len(padded) - 3 + i] for i in range(4)], axis=1)
        self._coefficients = np.einsum("kj,sjd->skd", _BASIS, windows)
        self.step = float(step)
        self.segments = len(self._coefficients)
        self.length = self.segments * self.step

    def __call__(self, u: np.ndarray, order: int = 0) -> np.ndarray:
        """The `order`-th derivative (0..3) with respect to u, at u (M,): (M, D)."""
        u = np.clip(np.asarray(u, dtype=np.float64), 0.0, self.length)
        segment = np.minimum((u / self.step).astype(int), self.segments - 1)
        t = u / self.step - segment
        c = self._coefficients[segment]
        if order == 0:
            value = c[:, 0] + t[:, None] * (c[:, 1] + t[:, None] * (c[:, 2] + t[:, None] * c[:, 3]))
        elif order == 1:
            value = c[:, 1] + t[:, None] * (2 * c[:, 2] + 3 * t[:, None] * c[:, 3])
        elif order == 2:
            value = 2 * c[:, 2] + 6 * t[:, None] * c[:, 3]
        elif order == 3:
            value = 6 * c[:, 3]
        else:
            raise ValueError("order must be 0, 1, 2 or 3")
        return value / self.step**order

    def derivative_bounds(self, samples_per_segment: int = 16) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per-dimension max |q'|, |q''|, |q'''| over the whole curve (see `segment_derivative_bounds`)."""
        d1, d2, d3 = self.segment_derivative_bounds(samples_per_segment)
        return d1.max(axis=0), d2.max(axis=0), d3.max(axis=0)

    def segment_derivative_bounds(self, samples_per_segment: int = 16) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Max |q'|, |q''|, |q'''| per segment and dimension, each (segments, D).

        |q''| is linear on each segment and |q'''| constant, so their maxima at segment ends are
        exact; |q'| is taken on a grid, and since q' changes by at most max|q''| * h / 2 between a
        point and its nearest grid point (grid spacing h), that much is added as a margin.
        """
        c = self._coefficients
        d2 = np.maximum(np.abs(2 * c[:, 2]), np.abs(2 * c[:, 2] + 6 * c[:, 3])) / self.step**2
        d3 = np.abs(6 * c[:, 3]) / self.step**3
        t = np.linspace(0.0, 1.0, samples_per_segment + 1)[None, :, None]
        first = c[:, None, 1] + t * (2 * c[:, None, 2] + 3 * t * c[:, None, 3])  # (segments, samples, D)
        d1 = np.max(np.abs(first), axis=1) / self.step + d2 * self.step / (2 * samples_per_segment)
        return d1, d2, d3
