"""The simulated caregiver of the Teach benchmark and browser test: its strokes paint as the page's
brush does and fix the largest wrong region first; it stops when nothing a brush could fix is left."""

from __future__ import annotations

import cv2
import numpy as np

from benchmarks.caregiver import Stroke, correct, iou, next_stroke, paint


def _truth():
    t = np.zeros((240, 320), np.uint8)
    cv2.ellipse(t, (160, 120), (80, 60), 0, 0, 360, 1, -1)
    return t.astype(bool)


def test_a_stroke_paints_disks_along_its_line():
    mask = np.zeros((50, 80), bool)
    added = paint(mask, Stroke(True, 5, ((10, 10), (60, 10))))
    assert added[10, 10:61].all() and added[5:16, 35].all() and not added[17:, :].any()
    assert not paint(added, Stroke(False, 6, ((35, 10),)))[10, 31:40].any()


def test_the_largest_wrong_region_is_fixed_first_and_the_caregiver_stops_when_done():
    truth = _truth()
    mask = truth.copy()
    mask[60:180, 80:130] = False  # a big missed part
    mask[10:30, 10:40] = True  # a small patch of background marked as hair
    first = next_stroke(mask, truth)
    assert first.add and first.radius > 10
    fixed, strokes = correct(mask, truth, max_strokes=10, target_iou=0.99)
    assert 2 <= len(strokes) <= 10 and iou(fixed, truth) > iou(mask, truth) + 0.1
    assert next_stroke(truth, truth) is None
    assert correct(truth, truth)[1] == []
