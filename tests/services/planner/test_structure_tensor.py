"""Algorithm 2 against exact ground truth: conventions, error bounds, coherence."""

from __future__ import annotations

import numpy as np
import pytest

from services.planner.shock_filter import shock_filter
from services.planner.structure_tensor import find_orientations, structure_tensor
from studies.synthetic_hair import angle_error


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



def _whole_frame(grey: np.ndarray):
    return find_orientations(shock_filter(grey))


def _hair_in(shape: tuple[int, int], rows: slice, cols: slice) -> np.ndarray:
    """A blob of hair (an ellipse) filling the box rows x cols."""
    ys, xs = np.mgrid[0 : shape[0], 0 : shape[1]]
    cy, cx = (rows.start + rows.stop - 1) / 2, (cols.start + cols.stop - 1) / 2
    ry, rx = (rows.stop - rows.start) / 2, (cols.stop - cols.start) / 2
    return ((ys - cy) / ry) ** 2 + ((xs - cx) / rx) ** 2 <= 1.0


@pytest.mark.parametrize("rows, cols", [(slice(150, 260), slice(200, 330)), (slice(0, 90), slice(0, 120)),
                                        (slice(300, 480), slice(560, 640))], ids=["inside", "top-left corner", "bottom-right edges"])
def test_the_field_on_the_hairs_box_is_the_whole_frames_at_every_hair_pixel(wavy_hair, rows, cols) -> None:
    """The planner filters only the hair's bounding box widened by the filters' reach; at hair
    pixels that must give the whole frame's field exactly, wherever the hair lies in the frame."""
    from services.planner.frame_planner import hair_orientations
    from services.planner.row_strips import Scratch

    grey, hair = wavy_hair.grey, _hair_in(wavy_hair.grey.shape, rows, cols)
    whole, mine = _whole_frame(grey), hair_orientations(grey, hair, Scratch())
    assert np.array_equal(mine.theta[hair], whole.theta[hair])
    assert np.array_equal(mine.coherence[hair], whole.coherence[hair])
    assert not mine.coherence[:, : max(cols.start - 30, 0)].any() and not mine.coherence[:, cols.stop + 30 :].any()


def test_a_box_narrower_than_the_filters_reach_changes_the_field(wavy_hair, monkeypatch) -> None:
    """The check above can fail: with the box widened by less than the filters' reach, hair pixels
    near the box's edge get other values."""
    from services.planner import frame_planner
    from services.planner.row_strips import Scratch

    grey, hair = wavy_hair.grey, _hair_in(wavy_hair.grey.shape, slice(150, 260), slice(200, 330))
    monkeypatch.setattr(frame_planner, "shock_reach_px", lambda: 4)
    mine, whole = frame_planner.hair_orientations(grey, hair, Scratch()), _whole_frame(grey)
    assert not np.array_equal(mine.theta[hair], whole.theta[hair])


def test_no_hair_gives_no_orientation() -> None:
    from services.planner.frame_planner import hair_orientations
    from services.planner.row_strips import Scratch

    field = hair_orientations(np.full((48, 64), 90, np.uint8), np.zeros((48, 64), bool), Scratch())
    assert not field.theta.any() and not field.coherence.any()
