"""The box around the hair that the network looks at, and the segmenter's use of it."""

from types import SimpleNamespace

import numpy as np
import pytest
import torch
from torch import nn

from services.segmenter.hair_roi import BOX_MARGIN, RoiBox, box_around, crop_to_input, paste_probability
from services.segmenter.segment import Segmenter

INPUT = (96, 72)


def blob(shape=(480, 640), x0=300, y0=200, x1=380, y1=260) -> np.ndarray:
    mask = np.zeros(shape, dtype=bool)
    mask[y0:y1, x0:x1] = True
    return mask


def test_no_hair_no_box():
    assert box_around(np.zeros((480, 640), dtype=bool), INPUT, 0.25) is None


def test_box_holds_the_hair_with_its_margin_at_the_network_aspect():
    box = box_around(blob(), INPUT, 0.25)
    assert box.width / box.height == pytest.approx(INPUT[0] / INPUT[1], abs=0.02)
    assert box.x <= 300 - 20 and box.x + box.width >= 380 + 20  # 80 px wide: 20 px each side
    assert box.y <= 200 and box.y + box.height >= 260
    assert blob()[box.slices].sum() == blob().sum()


def test_small_hair_never_gets_a_box_below_the_network_input():
    box = box_around(blob(x0=320, y0=240, x1=324, y1=243), INPUT, 0.25)
    assert (box.width, box.height) == INPUT


def test_box_near_the_edge_is_shifted_inside_the_frame():
    box = box_around(blob(x0=0, y0=0, x1=120, y1=60), INPUT, 0.5)
    assert box.x == 0 and box.y == 0
    assert blob(x0=0, y0=0, x1=120, y1=60)[box.slices].sum() == 120 * 60


def test_hair_larger_than_the_frame_gets_the_whole_frame():
    assert box_around(np.ones((480, 640), dtype=bool), INPUT, 0.25) == RoiBox.whole((480, 640))


def test_crop_then_paste_puts_the_box_back_where_it_was():
    ys, xs = np.mgrid[0:480, 0:640]
    smooth = (0.5 + 0.5 * np.sin(xs / 40.0) * np.cos(ys / 50.0)).astype(np.float32)
    box = RoiBox(200, 150, 192, 144)
    back = paste_probability(crop_to_input(smooth, box, INPUT), box, smooth.shape)
    assert np.abs(back[box.slices] - smooth[box.slices]).max() < 0.05
    outside = np.ones_like(smooth, dtype=bool)
    outside[box.slices] = False
    assert not back[outside].any()


class RedIsHair(nn.Module):
    """A stand-in network: hair wherever the image is red, at any scale."""

    def __init__(self, roi_margin: float) -> None:
        super().__init__()
        self.config = SimpleNamespace(roi_margin=roi_margin)
        self.calls: list[tuple[int, int]] = []

    def forward(self, rgb: torch.Tensor) -> torch.Tensor:
        self.calls.append(tuple(rgb.shape[-2:]))
        return 40.0 * (rgb[:, :1] - rgb[:, 1:2] - 0.4)


def red_frame(x0: int, y0: int) -> np.ndarray:
    rgb = np.full((480, 640, 3), 40, dtype=np.uint8)
    rgb[y0 : y0 + 90, x0 : x0 + 120] = (220, 30, 30)
    return rgb


def segmenter(roi_margin: float) -> Segmenter:
    return Segmenter(RedIsHair(roi_margin), input_size=INPUT, device=torch.device("cpu"))


def test_one_image_is_found_by_a_coarse_pass_then_looked_at_closely():
    seg = segmenter(0.25)
    truth = red_frame(260, 180)[..., 0] > 128
    result = seg.segment_image(red_frame(260, 180))
    exact = box_around(truth, INPUT, BOX_MARGIN)  # the coarse pass finds the hair to a few pixels
    assert abs(result.roi.x - exact.x) <= 4 and abs(result.roi.y - exact.y) <= 4
    assert abs(result.roi.width - exact.width) <= 8 and result.roi.width < 320
    assert (result.mask & truth).sum() / (result.mask | truth).sum() > 0.97


def test_a_stream_looks_where_the_hair_was_in_the_previous_frame():
    seg = segmenter(0.25)
    first = seg.segment_frame(red_frame(260, 180), 0)
    seg._network.calls.clear()
    second = seg.segment_frame(red_frame(266, 183), 33_000_000)
    assert second.roi == box_around(first.mask, INPUT, BOX_MARGIN)
    assert len(seg._network.calls) == 1  # no coarse pass while the hair is tracked
    seg.reset_stream()
    seg._network.calls.clear()
    seg.segment_frame(red_frame(266, 183), 66_000_000)
    assert len(seg._network.calls) == 2  # a fresh stream finds the hair again


def test_the_box_margin_is_the_segmenters_not_the_trainings():
    seg = Segmenter(RedIsHair(0.25), input_size=INPUT, device=torch.device("cpu"), box_margin=0.6)
    first = seg.segment_frame(red_frame(260, 180), 0)
    assert seg.segment_frame(red_frame(260, 180), 33_000_000).roi == box_around(first.mask, INPUT, 0.6)
    assert seg.segment_frame(red_frame(260, 180), 66_000_000).roi.width > box_around(first.mask, INPUT, BOX_MARGIN).width
    with pytest.raises(ValueError, match="box_margin"):
        Segmenter(RedIsHair(0.25), input_size=INPUT, device=torch.device("cpu"), box_margin=-0.1)


def test_weights_without_boxes_see_the_whole_frame():
    result = segmenter(0.0).segment_image(red_frame(260, 180))
    assert result.roi == RoiBox.whole((480, 640))
