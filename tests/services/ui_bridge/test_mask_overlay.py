"""The live view: tint and outline inside the mask only, the rest of the frame untouched, a decodable JPEG."""

import cv2
import numpy as np
import pytest

from services.ui_bridge.mask_overlay import (
    TINT_ALPHA,
    TINT_RGB,
    compose_view_bgr,
    encode_jpeg,
)


def _frame():
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 256, (48, 64, 3), dtype=np.uint8)
    mask = np.zeros((48, 64), np.uint8)
    mask[10:30, 20:50] = 1
    return rgb, mask


def test_outside_the_mask_is_the_frame_itself():
    rgb, mask = _frame()
    bgr = compose_view_bgr(rgb, mask)
    outline = cv2.dilate(mask, np.ones((3, 3), np.uint8)).astype(bool)
    np.testing.assert_array_equal(bgr[~outline], rgb[~outline][:, ::-1])


def test_inside_the_mask_is_blended_with_the_tint_and_the_edge_is_solid():
    rgb, mask = _frame()
    bgr = compose_view_bgr(rgb, mask)
    tint_bgr = np.array(TINT_RGB[::-1], float)
    inner = cv2.erode(mask, np.ones((3, 3), np.uint8)).astype(bool)
    expected = rgb[inner][:, ::-1] * (1 - TINT_ALPHA) + tint_bgr * TINT_ALPHA
    assert np.abs(bgr[inner].astype(float) - expected).max() <= 1.0
    np.testing.assert_array_equal(bgr[10, 30], tint_bgr.astype(np.uint8))  # top edge of the box
    np.testing.assert_array_equal(bgr[29, 49], tint_bgr.astype(np.uint8))  # bottom-right corner


def test_no_mask_or_empty_mask_leaves_the_frame_alone():
    rgb, mask = _frame()
    np.testing.assert_array_equal(compose_view_bgr(rgb, None), rgb[:, :, ::-1])
    np.testing.assert_array_equal(compose_view_bgr(rgb, np.zeros_like(mask)), rgb[:, :, ::-1])


def test_a_mask_of_another_size_is_refused():
    rgb, _ = _frame()
    with pytest.raises(ValueError, match="does not match"):
        compose_view_bgr(rgb, np.zeros((10, 10), np.uint8))


def test_jpeg_round_trip_keeps_size_and_colour():
    rgb = np.zeros((48, 64, 3), np.uint8)
    rgb[:, :32] = (200, 30, 30)
    data = encode_jpeg(compose_view_bgr(rgb, None))
    back = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    assert back.shape == (48, 64, 3)
    assert np.abs(back[24, 8].astype(int) - (30, 30, 200)).max() < 12  # BGR: red stays red
