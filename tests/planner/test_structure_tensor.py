"""Algorithm 2 against exact ground truth: conventions, error bounds, coherence."""

from __future__ import annotations

import numpy as np
import pytest

from services.planner.shock_filter import shock_filter
from services.planner.structure_tensor import find_orientations, structure_tensor

from .synthetic_hair import angle_error


def stripes(theta: float, wavelength: float = 8.0, shape: tuple[int, int] = (120, 160)) -> np.ndarray:
    """Grey stripes running along direction (cos theta, sin theta) in (x right, y down) pixels."""
    h, w = shape
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float64)
    across = -np.sin(theta) * xs + np.cos(theta) * ys  # coordinate perpendicular to the stripes
    return (128 + 100 * np.sin(2 * np.pi * across / wavelength)).astype(np.float32)


@pytest.mark.parametrize("degrees", [0, 20, 45, 70, 90, 115, 135, 160])
def test_theta_follows_stripes_in_image_coordinates(degrees: float) -> None:
    theta = np.radians(degrees)
    field = find_orientations(stripes(theta))
    inner = angle_error(field.theta[10:-10, 10:-10], theta)
    assert np.degrees(np.median(inner)) < 1.0
    assert field.coherence[10:-10, 10:-10].mean() > 0.9


def test_paper_formula_as_printed_mirrors_theta() -> None:
    """theta = 1/2 atan2(2 J12, J22 - J11) + pi/2 with J11 = <Ix Ix> gives pi/2 - theta."""
    for degrees in (10, 30, 60, 80):
        theta = np.radians(degrees)
        j11, j12, j22 = structure_tensor(stripes(theta))
        printed = np.mod(0.5 * np.arctan2(2 * j12, j22 - j11) + np.pi / 2, np.pi)[10:-10, 10:-10]
        assert np.degrees(np.median(angle_error(printed, np.pi / 2 - theta))) < 1.0
        assert np.degrees(np.median(angle_error(printed, theta))) > abs(90 - 2 * degrees) - 1.0
        # With J11 taken along rows (image axes swapped), the printed formula is right.
        rows_first = np.mod(0.5 * np.arctan2(2 * j12, j11 - j22) + np.pi / 2, np.pi)[10:-10, 10:-10]
        assert np.degrees(np.median(angle_error(rows_first, theta))) < 1.0


def test_error_on_synthetic_strands_within_measured_bounds(wavy_hair, swirl_hair) -> None:
    # Measured (ALGORITHMS.md), wavy / swirl: median 5.86 / 5.14 deg and mean 8.41 / 7.15 raw;
    # median 4.50 / 4.13 and mean 6.00 / 5.40 after the shock filter.
    for hair in (wavy_hair, swirl_hair):
        raw = np.degrees(angle_error(find_orientations(hair.grey).theta, hair.theta))[hair.strands]
        shocked = find_orientations(shock_filter(hair.grey)).theta
        filtered = np.degrees(angle_error(shocked, hair.theta))[hair.strands]
        assert np.median(raw) < 6.5 and raw.mean() < 9.0
        assert np.median(filtered) < 5.0 and filtered.mean() < 6.5
        assert np.median(filtered) < np.median(raw)


def test_ranges_and_low_coherence_on_isotropic_noise() -> None:
    rng = np.random.default_rng(0)
    field = find_orientations(rng.normal(128, 30, (200, 200)))
    assert field.theta.dtype == np.float32 and field.coherence.dtype == np.float32
    assert field.theta.min() >= 0.0 and field.theta.max() < np.pi
    assert field.coherence.min() >= 0.0 and field.coherence.max() <= 1.0
    assert field.coherence.mean() < 0.5
    flat = find_orientations(np.full((50, 50), 77.0))
    assert np.all(flat.coherence == 0.0)


def test_row_strips_match_single_thread(wavy_hair) -> None:
    one = find_orientations(wavy_hair.grey, workers=1)
    two = find_orientations(wavy_hair.grey, workers=2)
    assert np.max(angle_error(one.theta, two.theta)) < 1e-5
    np.testing.assert_allclose(one.coherence, two.coherence, atol=1e-5)
