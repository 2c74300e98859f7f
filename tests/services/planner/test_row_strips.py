"""Row strips reproduce whole-image filters."""

from __future__ import annotations

import cv2
import numpy as np

from services.planner.row_strips import Scratch, map_row_strips


def test_map_row_strips_equals_the_whole_image_filter() -> None:
    image = np.random.default_rng(0).uniform(0, 255, (101, 64)).astype(np.float32)
    whole = cv2.GaussianBlur(image, (7, 7), 0)
    for workers in (1, 2, 3):
        out = np.empty_like(image)
        map_row_strips(lambda s, _buf: (cv2.GaussianBlur(s, (7, 7), 0),), image, 3, [out], workers, Scratch())
        np.testing.assert_allclose(out, whole, atol=1e-4)
    too_thin = np.empty_like(image)
    map_row_strips(lambda s, _buf: (cv2.GaussianBlur(s, (7, 7), 0),), image, 1, [too_thin], 3, Scratch())
    assert np.abs(too_thin - whole).max() > 0.1  # a halo below the filter's reach shows seams
