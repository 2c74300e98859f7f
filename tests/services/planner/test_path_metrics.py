"""path_metrics on synthetic arrays with known answers, and the study's set and start sampling."""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pytest

from services.planner import path_metrics as pm
from services.planner.path_integrator import PathParams, trace_path
from sim_world.clicks import sample_clicks
from studies.path_study import paper_styles
from studies.synthetic_hair import wavy_field

from .conftest import KINECT_K, exact_flow

H, W = 240, 320


def circle(cx: float, cy: float, r: float, start: float = 0.0, stop: float = 2 * np.pi, n: int = 200) -> np.ndarray:
    a = np.linspace(start, stop, n)
    return np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)])


@pytest.fixture(scope="module")
def rings() -> np.ndarray:
    """Orientation of concentric circles round (160, 120): tangent = radial angle + 90 deg."""
    ys, xs = np.mgrid[0:H, 0:W].astype(np.float64)
    return np.mod(np.arctan2(ys - 120, xs - 160) + np.pi / 2, np.pi)


def test_alignment_along_the_field_is_one_and_across_it_zero(rings) -> None:
    assert pm.flow_alignment(circle(160, 120, 80), rings) > 0.995
    radial = np.array([[170.0, 120.0], [300.0, 120.0]])
    assert pm.flow_alignment(radial, rings) < 0.01
    vertical = np.full((H, W), np.pi / 2)
    diagonal = np.array([[10.0, 10.0], [110.0, 110.0]])
    assert pm.flow_alignment(diagonal, vertical) == pytest.approx(math.cos(math.pi / 4), abs=1e-9)
    # Direction along the path does not matter: orientation is modulo pi.
    assert pm.flow_alignment(diagonal[::-1], vertical) == pytest.approx(pm.flow_alignment(diagonal, vertical))


def test_alignment_skips_tangents_off_the_hair_and_is_nan_with_none(rings) -> None:
    field = rings.copy()
    field[:, 160:] = np.nan  # right half is not hair
    # Only the tangents on the left half count.
    path = np.array([[20.0, 60.0], [300.0, 60.0]])
    left_only = pm.flow_alignment(np.array([[20.0, 60.0], [155.0, 60.0]]), rings)
    assert pm.flow_alignment(path, field) == pytest.approx(left_only, abs=0.02)
    assert math.isnan(pm.flow_alignment(np.array([[200.0, 60.0], [300.0, 60.0]]), field))
    assert math.isnan(pm.flow_alignment(np.array([[5.0, 5.0], [5.0, 5.0]]), rings))


def test_a_traced_path_on_a_known_field_scores_near_one() -> None:
    theta_fn = wavy_field()
    mask = np.zeros((480, 640), bool)
    mask[40:440, 60:580] = True
    flow = exact_flow(theta_fn, mask)
    ys, xs = np.mgrid[0:480, 0:640].astype(np.float64)
    truth = np.where(mask, np.mod(theta_fn(xs, ys), np.pi), np.nan)
    traced = trace_path(flow, (320.0, 60.0), PathParams(integrator="rk4"))
    assert pm.arc_length_px(traced.points) > 200
    assert pm.flow_alignment(traced.points, truth) > 0.99
    across = np.column_stack([np.linspace(80, 560, 50), np.full(50, 200.0)])
    assert pm.flow_alignment(across, truth) < 0.5


def test_straightness_and_length() -> None:
    line = np.column_stack([np.linspace(0, 30, 7), np.linspace(0, 40, 7)])
    assert pm.straightness(line) == pytest.approx(1.0)
    assert pm.arc_length_px(line) == pytest.approx(50.0)
    half = circle(0, 0, 50, 0, np.pi, 2000)
    assert pm.straightness(half) == pytest.approx(2 / np.pi, rel=1e-4)
    zigzag = np.array([[0, 0], [10, 10], [20, 0], [30, 10]], float)
    assert pm.straightness(zigzag) == pytest.approx(np.hypot(30, 10) / (3 * np.hypot(10, 10)))
    assert math.isnan(pm.straightness(np.array([[3.0, 3.0], [3.0, 3.0]])))


def test_resample_keeps_the_ends_and_the_length() -> None:
    half = circle(100, 100, 40, 0, np.pi, 500)
    p = pm.resample(half, 6.0)
    assert np.allclose(p[0], half[0]) and np.allclose(p[-1], half[-1])
    steps = np.linalg.norm(np.diff(p, axis=0), axis=1)
    assert np.all(steps[:-1] <= 6.0 + 1e-9) and np.all(steps[:-1] > 5.9)
    assert pm.arc_length_px(p) == pytest.approx(pm.arc_length_px(half), rel=2e-3)


def test_length_in_metres_on_planes_and_across_holes() -> None:
    f, z = KINECT_K[0, 0], 0.6
    flat = np.full((H, W), z)
    path = np.array([[50.0, 100.0], [250.0, 100.0]])
    assert pm.arc_length_m(path, flat, KINECT_K) == pytest.approx(200 * z / f, rel=1e-6)
    # The plane Z = 0.5 + 0.5 X (tilted away to the right): its points under a straight image
    # line are collinear, so the length is the 3D distance of the ends.
    xs = np.arange(W, dtype=np.float64)
    tilted = np.broadcast_to(0.5 / (1.0 - 0.5 * (xs - KINECT_K[0, 2]) / f), (H, W)).copy()
    ends = [np.array([(x - KINECT_K[0, 2]) * d / f, (100 - KINECT_K[1, 2]) * d / f, d])
            for x, d in ((50.0, tilted[100, 50]), (250.0, tilted[100, 250]))]  # fmt: skip
    assert pm.arc_length_m(path, tilted, KINECT_K) == pytest.approx(np.linalg.norm(ends[1] - ends[0]), rel=1e-3)
    holed = flat.copy()
    holed[:, 100:180] = 0.0  # no depth: bridged by the chord
    assert pm.arc_length_m(path, holed, KINECT_K) == pytest.approx(200 * z / f, rel=1e-6)
    off_mask = flat.copy()
    off_mask[:, 100:180] = 3.0  # the room behind a gap in the hair: not the path's surface
    mask = np.ones((H, W), bool)
    mask[:, 100:180] = False
    assert pm.arc_length_m(path, off_mask, KINECT_K, mask) == pytest.approx(200 * z / f, rel=1e-6)
    assert pm.arc_length_m(path, off_mask, KINECT_K) > 2 * 200 * z / f
    assert math.isnan(pm.arc_length_m(path, np.zeros((H, W)), KINECT_K))


def test_cumulative_length_reaches_each_point() -> None:
    f, z = KINECT_K[0, 0], 0.5
    flat = np.full((H, W), z)
    path = np.array([[50.0, 100.0], [53.0, 100.0], [53.0, 100.0], [150.0, 100.0], [150.0, 140.0]])  # one repeat
    along = pm.cumulative_arc_length_m(path, flat, KINECT_K)
    assert along == pytest.approx(np.array([0.0, 3.0, 3.0, 100.0, 140.0]) * z / f, abs=1e-9)
    assert along[-1] == pm.arc_length_m(path, flat, KINECT_K)
    holed = flat.copy()
    holed[:, 90:120] = 0.0  # no depth under the second stretch's middle: bridged, still on the plane
    assert pm.cumulative_arc_length_m(path, holed, KINECT_K) == pytest.approx(along, abs=1e-9)
    assert np.all(np.isnan(pm.cumulative_arc_length_m(path, np.zeros((H, W)), KINECT_K)))


def test_hair_surface_removes_strand_scale_roughness() -> None:
    rng = np.random.default_rng(0)
    rough = 0.6 + rng.uniform(-0.004, 0.004, (H, W))
    mask = np.zeros((H, W), bool)
    mask[20:220, 20:300] = True
    path = np.array([[40.0, 120.0], [280.0, 120.0]])
    flat_length = 240 * 0.6 / KINECT_K[0, 0]
    assert pm.arc_length_m(path, rough, KINECT_K, mask) > 1.5 * flat_length
    surface = pm.hair_surface(rough, mask)
    assert pm.arc_length_m(path, surface, KINECT_K, mask) == pytest.approx(flat_length, rel=0.03)
    assert np.all(surface[~mask] == 0) and abs(float(surface[mask].mean()) - 0.6) < 1e-3


def test_coverage_counts_pixels_within_the_half_width() -> None:
    mask = np.ones((101, 200), bool)
    line = np.array([[0.0, 50.0], [199.0, 50.0]])
    assert pm.coverage([line], mask, 10.0) == pytest.approx(21 / 101)
    assert pm.coverage([line, line.copy()], mask, 10.0) == pytest.approx(21 / 101)  # no double counting
    other = np.array([[0.0, 80.0], [199.0, 80.0]])
    assert pm.coverage([line, other], mask, 10.0) == pytest.approx((21 + 21) / 101)
    assert pm.coverage([], mask, 10.0) == 0.0
    assert pm.coverage([line], mask, 200.0) == 1.0
    lower = mask.copy()
    lower[:60] = False  # only hair counts
    assert pm.coverage([line], lower, 10.0) == pytest.approx(1 / 41)
    with pytest.raises(ValueError):
        pm.coverage([line], np.zeros_like(mask), 10.0)


def test_frame_score_counts_failed_starts(rings) -> None:
    mask = np.ones((H, W), bool)
    good = circle(160, 120, 60)
    score = pm.score_stroke(good, rings, np.full((H, W), 0.6), KINECT_K, 0.2, "max_length")
    frame = pm.score_frame([good, None, None, good], [score, None, None, score], mask, 8.0)
    assert (frame.starts, frame.failed, frame.failed_share, len(frame.strokes)) == (4, 2, 0.5, 2)
    assert frame.coverage == pytest.approx(pm.coverage([good], mask, 8.0))
    assert score.flow_alignment > 0.99 and score.straightness < 0.05
    assert score.length_m == pytest.approx(pm.arc_length_px(good) * 0.6 / KINECT_K[0, 0], rel=0.01)
    with pytest.raises(ValueError):
        pm.score_frame([good], [], mask, 8.0)


def test_orientation_error_is_modulo_pi() -> None:
    a = np.array([0.0, 0.1, np.pi / 2, np.nan])
    b = np.array([np.pi - 0.1, 0.1, 0.0, 1.0])
    err = pm.orientation_error_deg(a, b)
    assert err[:3] == pytest.approx([np.degrees(0.1), 0.0, 90.0])
    assert math.isnan(err[3])


def test_paper_set_balances_lengths_curls_and_colours() -> None:
    styles = paper_styles(10, seed=0)
    assert Counter(s.style.length for s in styles) == {"short": 10, "medium": 10, "long": 10}
    assert Counter(s.style.curl for s in styles) == {"straight": 10, "wavy": 10, "curly": 10}
    assert set(Counter(s.style.color for s in styles).values()) == {6}
    assert paper_styles(10, seed=0) == styles and paper_styles(10, seed=1) != styles
    small = paper_styles(1)
    assert len({s.style.curl for s in small}) == 3 and len({s.style.color for s in small}) == 3


def test_starts_lie_inside_the_eroded_mask() -> None:
    mask = np.zeros((H, W), bool)
    mask[50:150, 100:200] = True
    starts = sample_clicks(mask, 50, np.random.default_rng(3))
    assert starts.shape == (50, 2)
    assert np.all((starts[:, 0] >= 104) & (starts[:, 0] <= 195) & (starts[:, 1] >= 54) & (starts[:, 1] <= 145))
    assert len({(x, y) for x, y in starts}) == 50
    assert np.array_equal(starts, sample_clicks(mask, 50, np.random.default_rng(3)))
    thin = np.zeros((H, W), bool)
    thin[80:83, 10:300] = True  # 3 px: nothing survives the erosion, the mask itself is used
    x, y = sample_clicks(thin, 5, np.random.default_rng(0)).astype(int).T
    assert np.all(thin[y, x])
    with pytest.raises(ValueError, match="empty"):
        sample_clicks(np.zeros((H, W), bool), 1, np.random.default_rng(0))
