"""Algorithm 1: the fast filter equals the straightforward one, and it sharpens across the flow."""

from __future__ import annotations

import numpy as np
import pytest

from services.planner.row_strips import Scratch
from services.planner.shock_filter import shock_filter, shock_filter_reference
from services.planner.structure_tensor import find_orientations
from studies.synthetic_hair import angle_error


@pytest.mark.parametrize(
    "params",
    [{}, {"k_delta": 5, "k_e": 7, "k_m": 5, "c_blend": 0.5, "iterations": 2}],
    ids=["paper", "other"],
)
def test_fast_equals_reference(wavy_hair, params) -> None:
    reference = shock_filter_reference(wavy_hair.grey, **params)
    for workers in (1, 2):
        fast = shock_filter(wavy_hair.grey, workers=workers, **params)
        diff = np.abs(fast - reference)
        # Identical up to float ties in the sign of I_vv on a handful of pixels.
        assert np.mean(diff > 1e-3) < 1e-4
        assert diff.max() < 30.0


def test_fast_equals_reference_on_noise() -> None:
    noise = np.random.default_rng(3).uniform(0, 255, (97, 131)).astype(np.float32)
    np.testing.assert_allclose(shock_filter(noise, workers=2), shock_filter_reference(noise), atol=1e-3)


def test_output_stays_within_input_range_and_constant_is_fixed() -> None:
    img = np.random.default_rng(1).uniform(40, 200, (64, 64))
    out = shock_filter(img, c_blend=0.3, iterations=4)
    assert out.min() >= img.min() - 1e-3 and out.max() <= img.max() + 1e-3
    np.testing.assert_array_equal(shock_filter(np.full((40, 50), 99.0)), 99.0)


def test_sharpens_blurred_stripes() -> None:
    ys, xs = np.mgrid[0:96, 0:96].astype(np.float64)
    soft = 128 + 60 * np.sin(2 * np.pi * (xs + 0.3 * ys) / 12.0)
    out = shock_filter(soft, c_blend=0.5, iterations=6)
    # Shocks push every pixel towards its stripe's extreme: the profile gets squarer.
    assert np.mean(np.abs(out - 128)) > np.mean(np.abs(soft - 128)) + 5.0


def test_improves_orientation_of_strands(swirl_hair) -> None:
    raw = angle_error(find_orientations(swirl_hair.grey).theta, swirl_hair.theta)
    filtered = angle_error(find_orientations(shock_filter(swirl_hair.grey)).theta, swirl_hair.theta)
    assert np.mean(filtered[swirl_hair.strands]) < np.mean(raw[swirl_hair.strands])


def test_scratch_reuse_gives_same_result(wavy_hair) -> None:
    scratch = Scratch()
    first = shock_filter(wavy_hair.grey, scratch=scratch).copy()
    shock_filter(wavy_hair.grey[::-1].copy(), scratch=scratch)
    again = shock_filter(wavy_hair.grey, scratch=scratch)
    np.testing.assert_array_equal(first, again)


def test_rejects_colour_images() -> None:
    with pytest.raises(ValueError, match="grey"):
        shock_filter(np.zeros((10, 10, 3)))
