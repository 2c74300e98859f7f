"""The smoothing study: noisy still streams, flicker, and smoothing on vs off."""

import numpy as np
import torch

from services.segmenter.segment import Segmenter
from services.segmenter.temporal_smoothing import SmoothingConfig
from training.smoothing_study import StreamNoise, flicker, noisy_frame, stream_scores


def test_flicker_is_the_share_of_pixels_that_change_between_frames():
    a = np.zeros((4, 5), bool)
    b = a.copy()
    b[0, :] = True  # 5 of 20 pixels
    assert flicker([a, a, a]) == 0.0
    assert flicker([a, b, a]) == 0.25
    assert flicker([a]) == 0.0


def test_noisy_frames_differ_from_frame_to_frame_and_drop_depth():
    rng = np.random.default_rng(0)
    rgb = np.full((60, 80, 3), 120, np.uint8)
    depth = np.full((60, 80), 800, np.uint16)
    (c1, d1), (c2, d2) = (noisy_frame(rgb, depth, StreamNoise(depth_dropout=0.1), rng) for _ in range(2))
    assert c1.dtype == np.uint8 and c1.shape == rgb.shape and not np.array_equal(c1, c2)
    assert 0.07 < np.mean(d1 == 0) < 0.13 and not np.array_equal(d1 == 0, d2 == 0)
    assert set(np.unique(d1)) <= {0, 800}
    assert noisy_frame(rgb, None, StreamNoise(), rng)[1] is None


class DarkIsHair(torch.nn.Module):
    """A one-layer 'network': the darker the pixel, the likelier hair (hair is the dark top here)."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return 30.0 * (0.5 - x.mean(dim=1, keepdim=True))


def test_smoothing_steadies_the_mask_of_a_noisy_stream():
    rows = np.linspace(60, 200, 96)[:, None, None]  # a soft edge: many pixels near the threshold
    rgb = np.broadcast_to(rows, (96, 128, 3)).astype(np.uint8)
    truth = rgb[..., 0] < 128
    flickers = {}
    for alpha in (0.9, 0.5):  # the paper's weight of the newest frame, and a stronger filter
        segmenter = Segmenter(DarkIsHair(), input_size=(64, 48), smoothing=SmoothingConfig(alpha=alpha))
        scores = stream_scores(segmenter, rgb, None, None, truth, np.random.default_rng(1), frames=8,
                               noise=StreamNoise(colour_sigma=25.0))
        assert scores["off"]["flicker"] > 0.01  # the mask's edge jumps with the noise...
        flickers[alpha] = scores["on"]["flicker"] / scores["off"]["flicker"]
    assert flickers[0.5] < flickers[0.9] < 0.95  # ...and the filter steadies it, the more the lower alpha
    assert all(0.0 <= s["iou"] <= 1.0 for s in scores.values())
