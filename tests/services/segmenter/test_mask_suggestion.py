"""The Teach mode's suggestion on arrays: a rough, wide stroke is trimmed to the hair's edge, the
depth keeps a hair-coloured wall out, an untouched good mask stays good, an empty one stays empty."""

from __future__ import annotations

import cv2
import numpy as np

from services.segmenter.mask_suggestion import suggest_mask


def _scene(seed=0):
    """A textured dark ellipse of hair on a lighter, textured background; depth 0.8 m on the hair,
    1.8 m behind; the probability a blurred copy of the hair with its left part missed."""
    rng = np.random.default_rng(seed)
    h, w = 240, 320
    hair = np.zeros((h, w), np.uint8)
    cv2.ellipse(hair, (160, 110), (70, 55), 0, 0, 360, 1, -1)
    hair = hair.astype(bool)
    rgb = np.empty((h, w, 3), np.uint8)
    rgb[:] = (170, 160, 150)
    rgb[hair] = (40, 28, 20)
    rgb = np.clip(rgb + rng.normal(0, 8, rgb.shape), 0, 255).astype(np.uint8)
    depth = np.where(hair, 800, 1800).astype(np.uint16)
    probability = cv2.GaussianBlur(hair.astype(np.float32), (9, 9), 3)
    probability[:, :125] *= 0.3
    return rgb, depth, hair, probability


def _iou(a, b):
    return (a & b).sum() / (a | b).sum()


def test_a_rough_wide_stroke_is_trimmed_to_the_edge():
    rgb, depth, hair, probability = _scene()
    network = probability > 0.5
    painted = network.copy()
    cv2.circle(view := painted.view(np.uint8), (105, 110), 40, 1, -1)  # a wide brush over the missed left part
    painted = view.astype(bool)
    snapped = suggest_mask(rgb, depth, painted, probability, network)
    assert _iou(painted, hair) < 0.93
    assert _iou(snapped, hair) > _iou(painted, hair) + 0.04 and _iou(snapped, hair) > 0.95


def test_the_depth_keeps_a_hair_coloured_wall_out():
    rgb, depth, hair, probability = _scene(1)
    rgb[:, 250:] = rgb[hair][0]  # a wall as dark as the hair, right of it, touching it
    network = probability > 0.5
    grown = network.copy()
    grown[60:160, 200:290] = True  # the caregiver's stroke spilt onto the wall
    snapped = suggest_mask(rgb, depth, grown, probability, network)
    assert not snapped[:, 250:].any()
    without_depth = suggest_mask(rgb, None, grown, probability, network)
    assert without_depth[:, 250:].sum() > snapped[:, 250:].sum()


def test_a_good_mask_left_alone_stays_good_and_an_empty_one_empty():
    rgb, depth, hair, _ = _scene(2)
    probability = cv2.GaussianBlur(hair.astype(np.float32), (9, 9), 3)
    good = probability > 0.5
    assert _iou(suggest_mask(rgb, depth, good, probability, good), hair) > _iou(good, hair) - 0.01
    empty = np.zeros_like(hair)
    assert not suggest_mask(rgb, depth, empty, probability, empty).any()
