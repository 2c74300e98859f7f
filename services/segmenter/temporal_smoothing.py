"""Exponential smoothing of the hair probability over a stream of frames (the paper's eq. 1).

    mask_0 = Y_0,    mask_t = alpha * Y_t + (1 - alpha) * mask_{t-1},    alpha = 0.9

Y_t is the network's hair probability for frame t. The filter damps single-frame dropouts from
sensor noise while a moving head still passes through. It restarts from the current frame
(mask_t = Y_t) when the scene changes abruptly, so a person walking into view is not ghosted
by the previous scene: when the mean absolute change of the probability exceeds a threshold,
when frames are missing for longer than a gap, when time runs backwards (a replay looping) or
when the image size changes.

Smoothing is linear, so it commutes with bilinear resizing: callers may smooth at the network's
small resolution and upsample afterwards, which is cheaper and gives the same result.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, kw_only=True)
class SmoothingConfig:
    """alpha: weight of the newest frame (paper: 0.9). reset_mean_change: mean |Y_t - mask_{t-1}|
    (probability units, 0..1) above which the filter restarts. max_gap_s: a longer pause between
    frame stamps restarts it."""

    alpha: float = 0.9
    reset_mean_change: float = 0.25
    max_gap_s: float = 0.5

    def __post_init__(self) -> None:
        if not 0.0 < self.alpha <= 1.0:
            raise ValueError(f"alpha must be in (0, 1], got {self.alpha}")
        if not 0.0 < self.reset_mean_change <= 1.0:
            raise ValueError(f"reset_mean_change must be in (0, 1], got {self.reset_mean_change}")
        if self.max_gap_s <= 0.0:
            raise ValueError(f"max_gap_s must be positive, got {self.max_gap_s}")


class ExponentialMaskSmoother:
    """Stateful filter; one instance per camera stream."""

    def __init__(self, config: SmoothingConfig = SmoothingConfig()) -> None:
        self.config = config
        self._state: np.ndarray | None = None
        self._last_stamp_ns: int | None = None
        self.last_update_reset = False  # whether the latest update restarted the filter

    def reset(self) -> None:
        self._state = None
        self._last_stamp_ns = None

    def update(self, probability: np.ndarray, stamp_ns: int) -> np.ndarray:
        """Feed Y_t (float, (H, W), values in [0, 1]) stamped `stamp_ns`; return mask_t (a copy)."""
        y = np.asarray(probability, dtype=np.float32)
        if self._needs_reset(y, stamp_ns):
            self._state = y.copy()
            self.last_update_reset = True
        else:
            # In place: state = alpha * y + (1 - alpha) * state, without temporaries at full size.
            self._state *= 1.0 - self.config.alpha
            self._state += self.config.alpha * y
            self.last_update_reset = False
        self._last_stamp_ns = stamp_ns
        return self._state.copy()

    def _needs_reset(self, y: np.ndarray, stamp_ns: int) -> bool:
        if self._state is None or self._last_stamp_ns is None or self._state.shape != y.shape:
            return True
        gap_s = (stamp_ns - self._last_stamp_ns) * 1e-9
        if gap_s < 0.0 or gap_s > self.config.max_gap_s:
            return True
        return float(np.mean(np.abs(y - self._state))) > self.config.reset_mean_change
