"""The paper's exponential smoothing, alpha = 0.9, and its resets."""

from __future__ import annotations

import numpy as np
import pytest

from services.segmenter.temporal_smoothing import ExponentialMaskSmoother, SmoothingConfig

FRAME_NS = 33_333_333  # 30 Hz


def test_follows_the_papers_recursion() -> None:
    smoother = ExponentialMaskSmoother()
    y0, y1, y2 = (np.full((4, 5), v, np.float32) for v in (0.2, 0.4, 0.3))
    assert np.allclose(smoother.update(y0, 0), 0.2)
    assert smoother.last_update_reset
    assert np.allclose(smoother.update(y1, FRAME_NS), 0.9 * 0.4 + 0.1 * 0.2)
    assert not smoother.last_update_reset
    assert np.allclose(smoother.update(y2, 2 * FRAME_NS), 0.9 * 0.3 + 0.1 * (0.9 * 0.4 + 0.1 * 0.2))


def test_damps_frame_to_frame_noise() -> None:
    rng = np.random.default_rng(0)
    truth = np.zeros((48, 64), np.float32)
    truth[10:40, 15:50] = 0.8
    smoother = ExponentialMaskSmoother()
    raw_errors, smoothed_errors = [], []
    for t in range(300):
        noisy = np.clip(truth + rng.normal(0, 0.08, truth.shape), 0, 1).astype(np.float32)
        smoothed = smoother.update(noisy, t * FRAME_NS)
        if t > 20:
            raw_errors.append(noisy - truth)
            smoothed_errors.append(smoothed - truth)
    # Steady-state variance ratio of the filter is alpha / (2 - alpha) = 0.82 for alpha = 0.9.
    ratio = np.std(smoothed_errors) / np.std(raw_errors)
    assert 0.85 < ratio < 0.95


def test_restarts_on_an_abrupt_scene_change() -> None:
    smoother = ExponentialMaskSmoother(SmoothingConfig(reset_mean_change=0.25))
    smoother.update(np.zeros((8, 8), np.float32), 0)
    scene = np.zeros((8, 8), np.float32)
    scene[:, :4] = 1.0  # half the frame changes by 1: mean change 0.5
    assert np.array_equal(smoother.update(scene, FRAME_NS), scene)
    assert smoother.last_update_reset


@pytest.mark.parametrize("gap_ns", [600_000_000, -FRAME_NS])
def test_restarts_after_a_gap_or_when_time_runs_back(gap_ns: int) -> None:
    smoother = ExponentialMaskSmoother(SmoothingConfig(max_gap_s=0.5))
    smoother.update(np.full((8, 8), 0.5, np.float32), 10 * FRAME_NS)
    after = smoother.update(np.full((8, 8), 0.6, np.float32), 10 * FRAME_NS + gap_ns)
    assert np.allclose(after, 0.6) and smoother.last_update_reset


def test_restarts_when_the_size_changes() -> None:
    smoother = ExponentialMaskSmoother()
    smoother.update(np.zeros((8, 8), np.float32), 0)
    assert smoother.update(np.ones((4, 4), np.float32), FRAME_NS).shape == (4, 4)
    assert smoother.last_update_reset


def test_returns_a_copy_of_its_state() -> None:
    smoother = ExponentialMaskSmoother()
    out = smoother.update(np.full((2, 2), 0.5, np.float32), 0)
    out[:] = 0.0
    assert np.allclose(smoother.update(np.full((2, 2), 0.5, np.float32), FRAME_NS), 0.5)


def test_rejects_alpha_outside_its_range() -> None:
    with pytest.raises(ValueError, match="alpha"):
        SmoothingConfig(alpha=0.0)
