"""What the page was shown, the start-point check against it, and where the cursor starts."""

import numpy as np
import pytest

from services.ui_bridge.shown_views import (
    ShownView,
    ShownViews,
    hair_guide,
    start_point_refusal,
)


def _view(seq, mask=None):
    return ShownView(seq, seq * 1000, 64, 48, mask, seq if mask is not None else -1, np.eye(3), np.eye(4))


def test_views_are_found_by_seq_and_the_oldest_go():
    views = ShownViews(keep=3)
    for seq in range(5):
        views.add(_view(seq))
    assert views.get(0) is None and views.get(1) is None
    assert views.get(4).frame_seq == 4 and views.latest().frame_seq == 4


def test_a_restarted_camera_reusing_seqs_replaces_the_old_view():
    views = ShownViews(keep=3)
    for seq in (7, 8, 9):
        views.add(_view(seq))
    views.add(_view(8))  # seq 8 again, newest now
    assert views.latest().frame_seq == 8
    views.add(_view(10))
    assert views.get(7) is None and views.get(9) is not None


def test_start_point_refusals():
    mask = np.zeros((48, 64), np.uint8)
    mask[10:20, 10:20] = 1
    view = _view(1, mask)
    assert start_point_refusal(view, 15, 15) is None
    assert "not on the hair" in start_point_refusal(view, 30, 30)
    assert "outside the camera image" in start_point_refusal(view, 64, 10)
    assert "outside the camera image" in start_point_refusal(view, -1, 10)
    assert "too old" in start_point_refusal(None, 15, 15)
    assert "has not been found" in start_point_refusal(_view(2), 15, 15)


def test_the_pixel_checked_is_the_one_clicked():
    mask = np.zeros((48, 64), np.uint8)
    mask[5, 7] = 1  # row 5, column 7: (x=7, y=5)
    view = _view(1, mask)
    assert start_point_refusal(view, 7.9, 5.2) is None
    assert start_point_refusal(view, 5, 7) is not None


def test_hair_guide_point_lies_on_a_crescent_whose_centroid_does_not():
    yy, xx = np.mgrid[:120, :160]
    outer = (xx - 80) ** 2 + (yy - 60) ** 2 < 50 ** 2
    inner = (xx - 95) ** 2 + (yy - 60) ** 2 < 45 ** 2
    mask = (outer & ~inner).astype(np.uint8)
    cy, cx = np.argwhere(mask).mean(axis=0)
    assert not mask[int(cy), int(cx)]
    guide = hair_guide(mask)
    x, y = guide["point"]
    assert mask[y, x]
    bx, by, bw, bh = guide["box"]
    ys, xs = np.nonzero(mask)
    assert (bx, by, bx + bw - 1, by + bh - 1) == (xs.min(), ys.min(), xs.max(), ys.max())


@pytest.mark.parametrize("mask", [None, np.zeros((48, 64), np.uint8)])
def test_no_hair_no_guide(mask):
    assert hair_guide(mask) is None


def test_a_tiny_mask_still_guides():
    mask = np.zeros((48, 64), np.uint8)
    mask[21, 33] = 1
    assert hair_guide(mask)["point"] == [33, 21]
