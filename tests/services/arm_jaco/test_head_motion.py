"""Where the head is now: the latest estimate moved on at the estimates' own speed (head_motion.py)."""

from __future__ import annotations

import numpy as np
import pytest

from services.arm_jaco.head_motion import HeadMotion, HeadMotionSettings

FRAME_S = 1 / 30
START = np.array([0.4, 0.1, 0.45])


def _fed(velocity: np.ndarray, frames: int, noise_m: float = 0.0, seed: int = 0) -> tuple[HeadMotion, np.ndarray]:
    motion, rng = HeadMotion(HeadMotionSettings(lead_s=0.08)), np.random.default_rng(seed)
    for k in range(frames):
        centre = START + velocity * k * FRAME_S + rng.normal(0.0, noise_m, 3)
        motion.add(k * FRAME_S, centre)
    return motion, centre


def test_a_head_moving_steadily_is_looked_ahead_by_the_latency_and_the_time_since_its_estimate():
    v = np.array([0.0, 0.045, 0.0])  # a person shifting 3 cm over about a second
    motion, latest = _fed(v, 6)
    np.testing.assert_allclose(motion.velocity(), v, atol=1e-9)
    np.testing.assert_allclose(motion.ahead(latest, 0.02), latest + v * 0.10, atol=1e-9)
    np.testing.assert_allclose(motion.ahead(latest, 5.0), latest + v * 0.2, atol=1e-9)  # never past max_ahead_s


def test_a_still_head_with_noisy_estimates_is_barely_moved():
    motion, latest = _fed(np.zeros(3), 10, noise_m=0.001)
    assert np.linalg.norm(motion.ahead(latest, 0.0) - latest) < 0.003  # a millimetre's noise: under 3 mm ahead


def test_too_few_estimates_a_lost_head_a_repeated_stamp_or_an_implausible_speed_look_ahead_nothing():
    motion, latest = _fed(np.array([0.05, 0.0, 0.0]), 2)
    np.testing.assert_array_equal(motion.ahead(latest, 0.05), latest)
    motion, latest = _fed(np.array([0.05, 0.0, 0.0]), 6)
    motion.add(6 * FRAME_S, None)  # an estimate that is not ok: start again
    np.testing.assert_array_equal(motion.velocity(), np.zeros(3))
    motion, latest = _fed(np.array([0.05, 0.0, 0.0]), 6)
    motion.add(5 * FRAME_S, latest)  # a stamp that went back
    np.testing.assert_array_equal(motion.velocity(), np.zeros(3))
    motion, latest = _fed(np.array([0.5, 0.0, 0.0]), 6)  # half a metre a second: a lost track, not a head
    np.testing.assert_array_equal(motion.ahead(latest, 0.05), latest)
    with pytest.raises(ValueError):
        HeadMotionSettings(lead_s=0.08, min_estimates=1)


def test_only_the_estimates_of_the_last_window_count():
    motion = HeadMotion(HeadMotionSettings(lead_s=0.08, window_s=0.12))
    for k in range(10):  # still, then moving at 3 cm/s for the last five frames
        motion.add(k * FRAME_S, START + np.array([0.0, 0.03, 0.0]) * max(k - 5, 0) * FRAME_S)
    np.testing.assert_allclose(motion.velocity(), [0.0, 0.03, 0.0], atol=1e-9)
