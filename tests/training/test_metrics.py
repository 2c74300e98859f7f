"""IoU and F1 on hand-counted masks."""

from __future__ import annotations

import numpy as np
import pytest

from training.metrics import MaskScore, grouped_scores, mask_score, mean_score


def test_iou_and_f1_of_overlapping_masks() -> None:
    predicted = np.zeros((3, 4), bool)
    truth = np.zeros((3, 4), bool)
    predicted[0, :4] = True  # 4 pixels
    truth[0, 1:4] = True  # 6 pixels, 3 shared
    truth[1, 1:4] = True
    score = mask_score(predicted, truth)
    assert score.iou == pytest.approx(3 / 7)
    assert score.f1 == pytest.approx(2 * 3 / (4 + 6))


def test_both_empty_is_perfect_and_disjoint_is_zero() -> None:
    empty = np.zeros((2, 2), bool)
    assert mask_score(empty, empty) == MaskScore(1.0, 1.0)
    a, b = empty.copy(), empty.copy()
    a[0, 0], b[1, 1] = True, True
    assert mask_score(a, b) == MaskScore(0.0, 0.0)


def test_shapes_must_match() -> None:
    with pytest.raises(ValueError):
        mask_score(np.zeros((2, 2), bool), np.zeros((2, 3), bool))


def test_mean_and_grouped_scores() -> None:
    scores = [MaskScore(1.0, 1.0), MaskScore(0.5, 0.6), MaskScore(0.0, 0.2)]
    metas = [{"style": "curly"}, {"style": "curly"}, {"view": "left"}]
    overall = mean_score(scores)
    assert (overall.iou, overall.f1, overall.count) == (pytest.approx(0.5), pytest.approx(0.6), 3)
    groups = grouped_scores(scores, metas, "style")
    assert list(groups) == ["curly"]
    assert groups["curly"].iou == pytest.approx(0.75) and groups["curly"].count == 2
    assert np.isnan(mean_score([]).iou)


def test_isolated_error_counts_only_lone_true_pixels() -> None:
    from training.metrics import isolated_error

    truth = np.zeros((40, 40), bool)
    truth[10:30, 10:30] = True
    truth[20, 20] = False  # a hole inside the hair
    truth[5, 35] = True  # a lone hair pixel outside it
    smooth = np.zeros_like(truth)
    smooth[10:30, 10:30] = True  # the outline right, the hole and the lone pixel missed
    assert isolated_error(smooth, truth) == pytest.approx(2 / 401)
    # An outline one pixel off: 40 wrong pixels, of which only the hole, the lone pixel and the
    # square's two left corners (5 of their 8 neighbours are not hair) are isolated.
    shifted = np.roll(smooth, 1, axis=1)
    assert isolated_error(shifted, truth) == pytest.approx(4 / (400 + 20 + 1))
    assert isolated_error(truth, truth) == 0.0 and isolated_error(np.zeros_like(truth), np.zeros_like(truth)) == 0.0
