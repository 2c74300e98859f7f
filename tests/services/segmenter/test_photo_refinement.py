"""The hair of a photograph grown around a face from the network's surest pixels."""

from __future__ import annotations

import numpy as np

from services.segmenter.face_detection import Face
from services.segmenter.photo_refinement import refine_photo


def _portrait():
    """240x240: a grey backdrop, a skin-coloured face and neck, a brown cap of hair over the face,
    and a network that is sure of only the top of the hair."""
    rng = np.random.default_rng(0)
    rgb = np.empty((240, 240, 3), np.float32)
    rgb[:] = (170, 170, 165)
    yy, xx = np.mgrid[0:240, 0:240]
    hair = ((xx - 120) / 62.0) ** 2 + ((yy - 95) / 70.0) ** 2 < 1
    hair &= yy < 110
    face = ((xx - 120) / 40.0) ** 2 + ((yy - 120) / 48.0) ** 2 < 1
    neck = (abs(xx - 120) < 25) & (yy > 150)
    rgb[hair] = (110, 75, 40)
    rgb[(face | neck) & ~hair] = (225, 180, 150)
    rgb += rng.normal(0, 6, rgb.shape)
    probability = np.zeros((240, 240), np.float32)
    probability[hair & (yy < 50)] = 0.9
    probability[neck] = 0.4  # the network half takes the neck for hair
    return np.clip(rgb, 0, 255).astype(np.uint8), hair & ~face, probability


def test_the_hair_grows_from_its_surest_pixels_and_leaves_the_neck_and_the_room():
    rgb, hair, probability = _portrait()
    found = refine_photo(rgb, probability, [Face(x=80, y=80, side=80)])
    assert found is not None
    iou = (found & hair).sum() / (found | hair).sum()
    assert iou > 0.8, iou
    assert (probability > 0.5).sum() < 0.5 * hair.sum(), "the premise: the network alone found under half of it"
    assert not found[160:, 100:140].any(), "the neck under the chin is not hair"
    assert not found[:, :40].any() and not found[:, 200:].any(), "nor the room beside the head"


def test_without_a_face_or_likely_hair_the_usual_mask_stands():
    rgb, _, probability = _portrait()
    assert refine_photo(rgb, probability, []) is None
    assert refine_photo(rgb, np.zeros_like(probability), [Face(x=80, y=80, side=80)]) is None
