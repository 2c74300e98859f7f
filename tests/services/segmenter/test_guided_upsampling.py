"""Guided upsampling on arrays: the outline lands on the colour edge, not on the network's grid."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from services.segmenter.guided_upsampling import GuidedUpsampling, guided_coefficients, guided_upsample, upsampling_named

H, W = 240, 320  # full resolution; the "network" sees a quarter of it on each axis


def _scene() -> tuple[np.ndarray, np.ndarray]:
    """A dark curved hair region on light skin, its edge off the 4 px grid; (rgb, truth)."""
    ys, xs = np.mgrid[0:H, 0:W]
    truth = (xs - 160.0) ** 2 / 90.0**2 + (ys - 70.0) ** 2 / 110.0**2 < 1.0
    rgb = np.where(truth[..., None], np.array([70, 45, 30], np.uint8), np.array([225, 180, 160], np.uint8))
    rng = np.random.default_rng(0)
    rgb = np.clip(rgb + rng.normal(0, 6, rgb.shape), 0, 255).astype(np.uint8)
    return rgb, truth


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / (a | b).sum())


def test_the_outline_follows_the_colour_edge() -> None:
    rgb, truth = _scene()
    # What a network at a quarter of the resolution gives: the truth averaged to its grid, blurred,
    # and its outline one network pixel (4 px here) off to the right.
    small = cv2.resize(truth.astype(np.float32), (W // 4, H // 4), interpolation=cv2.INTER_AREA)
    small = np.roll(cv2.GaussianBlur(small, (0, 0), 1.5), 1, axis=1)
    bilinear = cv2.resize(small, (W, H), interpolation=cv2.INTER_LINEAR)
    seen = cv2.resize(rgb, (W // 4, H // 4), interpolation=cv2.INTER_AREA)
    guided = guided_upsample(small, seen, rgb, GuidedUpsampling(radius_px=4))
    assert guided.shape == (H, W) and guided.dtype == np.float32
    assert guided.min() >= 0.0 and guided.max() <= 1.0
    edge = cv2.morphologyEx(truth.astype(np.uint8), cv2.MORPH_GRADIENT, np.ones((9, 9), np.uint8)).astype(bool)
    wrong_bilinear = ((bilinear > 0.5) != truth)[edge].mean()
    wrong_guided = ((guided > 0.5) != truth)[edge].mean()
    assert wrong_bilinear > 0.2 and wrong_guided < 0.02, (wrong_bilinear, wrong_guided)
    assert _iou(guided > 0.5, truth) > 0.99 > 0.96 > _iou(bilinear > 0.5, truth)


def test_a_flat_guide_leaves_only_the_window_mean() -> None:
    rng = np.random.default_rng(1)
    p = rng.uniform(0, 1, (30, 40)).astype(np.float32)
    flat = np.full((30, 40, 3), 0.5, np.float32)
    a, b = guided_coefficients(flat, p, radius_px=2, eps=1e-4)
    assert np.abs(a).max() < 1e-4, "no colour variation: nothing to follow"
    mean = cv2.boxFilter(cv2.boxFilter(p, -1, (5, 5), borderType=cv2.BORDER_REFLECT), -1, (5, 5), borderType=cv2.BORDER_REFLECT)
    assert b == pytest.approx(mean, abs=1e-4)


def test_settings_are_validated() -> None:
    with pytest.raises(ValueError, match="radius_px"):
        GuidedUpsampling(radius_px=0)
    with pytest.raises(ValueError, match="eps"):
        GuidedUpsampling(eps=0.0)
    assert upsampling_named("guided") == GuidedUpsampling() and upsampling_named("bilinear") is None
    with pytest.raises(ValueError, match="one of"):
        upsampling_named("bicubic")


def test_the_torch_twin_equals_the_inference_filter_and_trains_through() -> None:
    import torch

    from services.segmenter.guided_upsampling import guided_upsample_tensor

    rgb, truth = _scene()
    small = cv2.GaussianBlur(cv2.resize(truth.astype(np.float32), (W // 4, H // 4), interpolation=cv2.INTER_AREA), (0, 0), 1.5)
    seen = cv2.resize(rgb, (W // 4, H // 4), interpolation=cv2.INTER_AREA)
    params = GuidedUpsampling(radius_px=4)
    colour = lambda a: torch.from_numpy(a.astype(np.float32) / 255.0).permute(2, 0, 1)[None]  # noqa: E731
    p = torch.from_numpy(small)[None, None].requires_grad_()
    out = guided_upsample_tensor(p, colour(seen), colour(rgb), params)
    assert out.shape == (1, 1, H, W)
    # float32 variances near eps in the flat regions: the two box filters' sums differ by ~1e-3 there.
    np.testing.assert_allclose(out[0, 0].clamp(0, 1).detach().numpy(), guided_upsample(small, seen, rgb, params), atol=3e-3)
    ((out - torch.from_numpy(truth.astype(np.float32))) ** 2).mean().backward()
    assert p.grad is not None and p.grad.abs().sum() > 0
