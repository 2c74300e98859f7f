"""The comb's speed limit by where it is: slow near the head, faster across free space.

The comb speed (a user setting, 0.05 m/s by default) is what combing needs. Applied to the whole
trajectory it also slows the transit from where the arm waits to the top of the approach, which is
most of a stroke's time (a 0.8 m transit takes 16 s or more at 0.05 m/s), and the paper's viewers
found the arm too slow. An assistive feeding arm on the same JACO caps linear speed at 0.15 m/s
and goes 0.06-0.08 m/s near the face (field notes). Here the limit is the comb speed within
`slow_within_m` of the head sphere's surface and rises linearly over `ramp_m` to `far_m_s`:
ramped rather than stepped, so that a path timed through it keeps a smooth speed. Timing
(timing.py) and validation (limits.py, in the planner and again in the driver) use the same rule.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SpeedZone:
    """centre (3,), radius_m: the head sphere (base frame, m); far_m_s: the comb's speed limit at
    `slow_within_m + ramp_m` or more from its surface."""

    centre: np.ndarray
    radius_m: float
    far_m_s: float
    slow_within_m: float = 0.06
    ramp_m: float = 0.10

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre", np.asarray(self.centre, dtype=np.float64).reshape(3))
        if self.radius_m <= 0 or self.far_m_s <= 0 or self.slow_within_m < 0 or self.ramp_m <= 0:
            raise ValueError("SpeedZone: radius, far speed and ramp must be > 0, slow_within_m >= 0")

    def nearness(self, points: np.ndarray) -> np.ndarray:
        """(...,) 1 within `slow_within_m` of the head sphere, falling over `ramp_m` to 0 beyond."""
        gap = np.linalg.norm(np.asarray(points, dtype=np.float64) - self.centre, axis=-1) - self.radius_m
        return 1.0 - np.clip((gap - self.slow_within_m) / self.ramp_m, 0.0, 1.0)

    def limit(self, points: np.ndarray, near_m_s: float) -> np.ndarray:
        """(...,) the comb's speed limit (m/s) at points (..., 3): `near_m_s` near the head, never
        below it (a comb speed above the far speed applies everywhere)."""
        return near_m_s + max(self.far_m_s - near_m_s, 0.0) * (1.0 - self.nearness(points))


def comb_speed_limit(zone: SpeedZone | None, comb_speed_m_s: float, points: np.ndarray) -> np.ndarray:
    """(N,) the comb's speed limit (m/s) at comb positions (N, 3): the comb speed everywhere
    without a zone."""
    if zone is None:
        return np.full(len(points), comb_speed_m_s)
    return zone.limit(points, comb_speed_m_s)
