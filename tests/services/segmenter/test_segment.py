"""The Segmenter pipeline, with a stand-in network whose answer is known: "hair" is red."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
from torch import nn

from services.segmenter.model import HairSegNet, ModelConfig, WeightsNotFoundError, save_weights
from services.segmenter.segment import Segmenter
from training.metrics import mask_score

H, W = 480, 640
K = np.array([[525.0, 0, 319.5], [0, 525.0, 239.5], [0, 0, 1]])
CPU = torch.device("cpu")


class RedIsHair(nn.Module):
    """Logit = 20 x (red - green): confident on red, confident background on green."""

    def forward(self, rgb: torch.Tensor) -> torch.Tensor:
        return 20.0 * (rgb[:, 0:1] - rgb[:, 1:2])


def scene(cx: int = 300) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    ys, xs = np.mgrid[0:H, 0:W]
    hair = (xs - cx) ** 2 / 180**2 + (ys - 230) ** 2 / 140**2 < 1.0
    rgb = np.zeros((H, W, 3), np.uint8)
    rgb[..., 1] = 180
    rgb[hair] = (200, 40, 30)
    depth = np.where(hair, 800, 2000).astype(np.uint16)
    return rgb, depth, hair


def segmenter(size: tuple[int, int] = (160, 120)) -> Segmenter:
    return Segmenter(RedIsHair(), input_size=size, device=CPU)


@pytest.mark.parametrize("size", [(160, 120), (224, 168)])
def test_full_resolution_mask_lines_up_with_the_image(size: tuple[int, int]) -> None:
    rgb, _, hair = scene()
    result = segmenter(size).segment_image(rgb)
    assert result.mask.shape == (H, W) and result.probability.shape == (H, W)
    assert mask_score(result.mask, hair).iou > 0.98
    assert result.plane is None and result.smoothing_reset


def test_plane_of_a_flat_patch_faces_the_camera() -> None:
    rgb, depth, _ = scene()
    plane = segmenter().segment_image(rgb, depth, K, 0.001).plane
    assert np.allclose(plane.normal, [0, 0, -1], atol=1e-6)
    assert plane.point[2] == pytest.approx(0.8)
    # The hair's centre (300, 230) back-projected at 0.8 m.
    assert plane.point[0] == pytest.approx((300 - 319.5) * 0.8 / 525, abs=0.005)
    assert plane.point[1] == pytest.approx((230 - 239.5) * 0.8 / 525, abs=0.005)


def test_stream_smooths_with_alpha_at_full_resolution() -> None:
    first, _, _ = scene(cx=300)
    second, _, _ = scene(cx=306)  # a small move: no reset
    seg = segmenter()
    p1 = seg.segment_image(first).probability
    p2 = seg.segment_image(second).probability
    seg.segment_frame(first, stamp_ns=0)
    streamed = seg.segment_frame(second, stamp_ns=33_000_000)
    assert not streamed.smoothing_reset
    # Smoothing at the network's resolution then upsampling equals smoothing at full resolution.
    assert np.allclose(streamed.probability, 0.9 * p2 + 0.1 * p1, atol=1e-5)


def test_one_image_leaves_the_stream_state_alone() -> None:
    rgb, _, _ = scene()
    seg = segmenter()
    seg.segment_frame(rgb, stamp_ns=0)
    seg.segment_image(np.zeros_like(rgb))
    assert not seg.segment_frame(rgb, stamp_ns=33_000_000).smoothing_reset


def test_timings_are_reported() -> None:
    rgb, depth, _ = scene()
    timing = segmenter().segment_image(rgb, depth, K).timing
    assert timing.network_ms > 0 and timing.refine_ms > 0 and timing.plane_ms > 0


def test_bad_inputs_are_refused() -> None:
    rgb, depth, _ = scene()
    with pytest.raises(ValueError, match="registered"):
        segmenter().segment_image(rgb, depth[:-1])
    with pytest.raises(ValueError, match="uint8"):
        segmenter().segment_image(rgb.astype(np.float32))


def test_missing_weights_file(tmp_path: Path) -> None:
    with pytest.raises(WeightsNotFoundError, match="train-segmenter"):
        Segmenter.from_weights(tmp_path / "missing.pt")


def test_input_size_comes_from_the_weights(tmp_path: Path) -> None:
    save_weights(HairSegNet(ModelConfig(input_width=96, input_height=72)), tmp_path / "w.pt")
    seg = Segmenter.from_weights(tmp_path / "w.pt", device=CPU)
    assert seg.input_size == (96, 72)
    assert seg.network_probability(cv2.resize(scene()[0], (320, 240))).shape == (72, 96)
