"""Frames and masks paired by frame seq, with skipped frames falling back to the nearest earlier one."""

import numpy as np
import pytest

from common.frame_history import FrameHistory, FrameUnavailable
from tests.common.samples import samples


def _frame(seq: int, stamp_ns: int):
    f = samples()["camera/rgbd"]
    f.seq, f.stamp_ns = seq, stamp_ns
    return f


def _mask(frame_seq: int, stamp_ns: int):
    m = samples()["hair/mask"]
    m.frame_seq, m.frame_stamp_ns = frame_seq, stamp_ns
    return m


def test_exact_latest_skipped_and_stale_frames():
    h = FrameHistory(history_s=1.0)
    with pytest.raises(FrameUnavailable, match="no camera frame"):
        h.frame()
    for seq in (10, 11, 13):
        h.add_frame(_frame(seq, seq * 100_000_000))
    assert h.frame(11).seq == 11 and h.frame().seq == 13
    assert h.frame(12).seq == 11, "a skipped frame falls back to the one before it"
    h.add_frame(_frame(30, 30 * 100_000_000))
    with pytest.raises(FrameUnavailable, match="no longer held"):
        h.frame(12)


def test_masks_pair_with_the_same_or_an_earlier_frame_within_the_lag():
    h = FrameHistory(history_s=5.0, max_mask_lag_s=0.5)
    h.add_frame(_frame(5, 1_000_000_000))
    with pytest.raises(FrameUnavailable, match="no hair mask for frame 5"):
        h.mask_for(h.frame(5))
    h.add_mask(_mask(4, 900_000_000))
    assert h.mask_for(h.frame(5)).frame_seq == 4
    h.add_frame(_frame(9, 2_000_000_000))
    with pytest.raises(FrameUnavailable, match="no hair mask for frame 9"):
        h.mask_for(h.frame(9))
    assert np.array_equal(h.mask_for(h.frame(5)).mask, samples()["hair/mask"].mask)


def test_the_latest_frame_is_the_latest_one_with_a_mask_when_the_segmenter_runs_behind():
    h = FrameHistory(history_s=5.0, max_mask_lag_s=0.5)
    for seq in range(20, 40):
        h.add_frame(_frame(seq, seq * 33_000_000))
    assert h.frame().seq == 39, "no mask at all: the latest frame"
    h.add_mask(_mask(22, 22 * 33_000_000))
    frame = h.frame()
    assert frame.seq == 22 and h.mask_for(frame).frame_seq == 22, "0.56 s behind the camera: still a pair"


def test_a_frame_whose_own_mask_was_skipped_pairs_with_the_next_one_within_the_lag():
    h = FrameHistory(history_s=5.0, max_mask_lag_s=0.5)
    h.add_frame(_frame(5, 1_000_000_000))
    h.add_mask(_mask(7, 1_066_000_000))
    h.add_mask(_mask(9, 1_132_000_000))
    assert h.mask_for(h.frame(5)).frame_seq == 7
    h.add_mask(_mask(5, 1_000_000_000))
    assert h.mask_for(h.frame(5)).frame_seq == 5, "its own mask first"
    h.add_frame(_frame(60, 3_000_000_000))
    with pytest.raises(FrameUnavailable, match="no hair mask for frame 60"):
        h.mask_for(h.frame(60))
