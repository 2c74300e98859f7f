"""The stop ramp on arrays: within the acceleration limits, at rest at the end, as short as they allow."""

from __future__ import annotations

import numpy as np
import pytest

from services.arm_jaco.stop_ramp import stop_cycles, stop_ramp

DT = 0.01
ACCEL = np.array([0.6, 0.6, 0.6, 0.8, 0.8, 0.8])


def _velocities(q0: np.ndarray, v0: np.ndarray, ramp: np.ndarray) -> np.ndarray:
    """Per-cycle velocities as a position-tracking servo sees them, starting from v0."""
    return np.vstack([v0, np.diff(np.vstack([q0, ramp]), axis=0) / DT])


@pytest.mark.parametrize("seed", range(5))
def test_ramp_stays_within_the_acceleration_limits_and_ends_at_rest(seed):
    rng = np.random.default_rng(seed)
    q0, v0 = rng.uniform(-3, 3, 6), rng.uniform(-0.6, 0.6, 6)
    ramp = stop_ramp(q0, v0, ACCEL, DT)
    v = _velocities(q0, v0, ramp)
    assert np.all(np.abs(np.diff(v, axis=0)) <= ACCEL * DT * (1 + 1e-9)), "no joint decelerates faster than its limit"
    assert np.allclose(v[-1], 0.0, atol=1e-12), "the last target holds still"
    # All joints keep the direction they had: every velocity is a non-negative multiple of v0.
    scale = v[1:] @ v0 / (v0 @ v0)
    assert np.allclose(v[1:], scale[:, None] * v0, atol=1e-12) and np.all(scale >= -1e-12)
    # As short as the limits allow: one cycle fewer would need a larger step on the slowest joint.
    assert len(ramp) - 1 < np.max(np.abs(v0) / (ACCEL * DT)) <= len(ramp)


def test_stopping_distance_of_one_joint_matches_constant_deceleration():
    v0 = np.array([0.3, 0, 0, 0, 0, 0])
    ramp = stop_ramp(np.zeros(6), v0, ACCEL, DT)
    assert len(ramp) == 50 == stop_cycles(v0, ACCEL, DT)  # 0.3 rad/s at 0.6 rad/s^2: 0.5 s
    # Discrete constant deceleration: sum over k = 1..n of v (1 - k/n) dt = v dt (n - 1) / 2.
    assert ramp[-1, 0] == pytest.approx(0.3 * DT * 49 / 2)
    assert np.all(ramp[:, 1:] == 0)


def test_at_rest_there_is_nothing_to_ramp():
    assert stop_ramp(np.ones(6), np.zeros(6), ACCEL, DT).shape == (0, 6)
    assert stop_cycles(np.zeros(6), ACCEL, DT) == 0
