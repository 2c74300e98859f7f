"""The stop ramp: from the commanded motion to rest as fast as the joint acceleration limits allow.

All joints slow down together and reach zero velocity on the same control cycle: the joint that
needs longest (|v_j| / a_j) sets the number of cycles n, and every joint sheds 1/n of its velocity
per cycle. The arm so keeps the direction it had in joint space (the tangent of its path) while it
stops, instead of each joint stopping on its own and bending the comb's path sideways; no joint
decelerates faster than its limit. Jerk is not limited: stopping promptly comes first (the planner's
jerk limit exists for smooth planned motion).
"""

from __future__ import annotations

import numpy as np


def stop_cycles(v: np.ndarray, acceleration: np.ndarray, dt: float) -> int:
    """Control cycles of `dt` s the ramp from velocity v (6,) rad/s to rest takes under `acceleration` (6,) rad/s^2."""
    need = np.max(np.abs(np.asarray(v, dtype=np.float64)) / (np.asarray(acceleration, dtype=np.float64) * dt))
    return int(np.ceil(need - 1e-9)) if need > 0 else 0


def stop_ramp(q: np.ndarray, v: np.ndarray, acceleration: np.ndarray, dt: float) -> np.ndarray:
    """Joint targets (n, 6), one per control cycle, from position q (6,) rad moving at v (6,) rad/s to rest.

    Target k (1-based) moves at v (1 - k/n) during its cycle, so the last target repeats the one
    before it (zero velocity); n = `stop_cycles(v, acceleration, dt)`, 0 when the arm is at rest.
    """
    q, v = np.asarray(q, dtype=np.float64), np.asarray(v, dtype=np.float64)
    n = stop_cycles(v, acceleration, dt)
    if n == 0:
        return np.empty((0, q.size))
    velocities = v[None] * (1.0 - np.arange(1, n + 1)[:, None] / n)
    return q[None] + np.cumsum(velocities, axis=0) * dt
