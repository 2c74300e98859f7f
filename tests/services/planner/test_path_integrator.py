"""Algorithm 3 and its extensions on analytic flow fields with exact orientation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from services.planner.path_integrator import (
    FlowField,
    PathParams,
    StopReason,
    initial_direction,
    trace_path,
)
from services.planner.structure_tensor import OrientationField
from studies.synthetic_hair import ThetaFn, swirl_field, wavy_field

from .conftest import exact_flow

SHAPE = (480, 640)


def full_mask(shape: tuple[int, int] = SHAPE) -> np.ndarray:
    return np.ones(shape, bool)


def constant(theta: float):
    return lambda x, y: np.full(np.shape(x), theta)


def tangents(points: np.ndarray) -> np.ndarray:
    d = np.diff(points, axis=0)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def flow_alignment(points: np.ndarray, theta_fn) -> float:
    """Mean |cos| between the path's steps and the true orientation at the steps' midpoints."""
    mid = 0.5 * (points[1:] + points[:-1])
    t = theta_fn(mid[:, 0], mid[:, 1])
    u = tangents(points)
    return float(np.mean(np.abs(u[:, 0] * np.cos(t) + u[:, 1] * np.sin(t))))


def straightness(points: np.ndarray) -> float:
    """Chord over arc length: 1 for a straight stroke."""
    arc = np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1))
    return float(np.linalg.norm(points[-1] - points[0]) / arc)


@pytest.mark.parametrize("integrator, bound", [("euler", 0.995), ("rk2", 0.999), ("rk4", 0.999)])
def test_path_follows_the_field(integrator: str, bound: float) -> None:
    theta_fn = wavy_field()
    flow = exact_flow(theta_fn, full_mask())
    for start in [(100.0, 20.0), (320.0, 50.0), (500.0, 10.0)]:
        path = trace_path(flow, start, PathParams(integrator=integrator))
        assert len(path.points) > 30
        assert flow_alignment(path.points, theta_fn) > bound


def test_never_turns_back_on_a_noisy_field() -> None:
    rng = np.random.default_rng(5)
    noise = rng.normal(0.0, 0.35, SHAPE)  # radians of per-pixel orientation noise
    theta = np.mod(np.pi / 2 + noise, np.pi).astype(np.float32)
    field = OrientationField(theta=theta, coherence=np.ones(SHAPE, np.float32))
    flow = FlowField.from_orientation(field, full_mask(), smoothing_px=0.0)  # the noise as it is
    # With the turn bound at 90 deg only the sign rule keeps the path from reversing.
    params = PathParams(max_turn_rad=math.pi / 2, max_length_px=2000.0)
    for start in rng.uniform([50, 10], [590, 100], (20, 2)):
        path = trace_path(flow, tuple(start), params)
        t = tangents(path.points)
        assert path.stop_reason in (StopReason.LEFT_IMAGE, StopReason.LEFT_HAIR)
        assert len(t) > 30
        assert np.all(np.sum(t[1:] * t[:-1], axis=1) >= 0.0)


def test_field_averaged_at_the_step_scale_carries_strokes_through_pixel_noise() -> None:
    # Hair falling straight down with 0.5 rad of per-pixel orientation noise, on a band of hair.
    rng = np.random.default_rng(7)
    mask = np.zeros(SHAPE, bool)
    mask[40:440, 100:540] = True
    theta = np.mod(np.pi / 2 + rng.normal(0.0, 0.5, SHAPE), np.pi).astype(np.float32)
    field = OrientationField(theta=theta, coherence=np.ones(SHAPE, np.float32))
    starts = [tuple(p) for p in rng.uniform([150, 50], [490, 100], (20, 2))]
    raw = [trace_path(FlowField.from_orientation(field, mask, smoothing_px=0.0), p) for p in starts]
    smooth = [trace_path(FlowField.from_orientation(field, mask), p) for p in starts]
    # One pixel per step: a noisy sample turns the heading past 45 deg within a few steps.
    assert sum(p.stop_reason is StopReason.SHARP_TURN for p in raw) >= 15
    assert np.median([len(p.points) for p in raw]) < 15
    # Averaged at k: every stroke runs down to the hair's lower edge, along the true flow.
    assert all(p.stop_reason is StopReason.LEFT_HAIR and p.points[-1][1] > 440 - 6 - 1 for p in smooth)
    assert np.mean([flow_alignment(p.points, constant(np.pi / 2)) for p in smooth]) > 0.99


def test_averaging_keeps_the_hair_edge_at_full_strength_and_the_background_empty() -> None:
    mask = np.zeros(SHAPE, bool)
    mask[100:300, 200:400] = True
    flow = exact_flow(constant(np.radians(30)), mask)  # averaged by default
    conf = np.hypot(flow.c2, flow.s2)
    assert np.allclose(conf[mask], 1.0, atol=1e-5)  # normalised by the hair's share of the window
    assert np.all(conf[~mask] == 0.0)
    assert np.allclose(flow.theta()[mask], np.radians(30), atol=1e-5)


def test_stops_at_the_mask_edge() -> None:
    mask = np.zeros(SHAPE, bool)
    mask[50:300, 100:500] = True
    flow = exact_flow(constant(np.pi / 2), mask)  # straight down
    path = trace_path(flow, (250.0, 60.0), PathParams())
    last = path.points[-1]
    assert path.stop_reason is StopReason.LEFT_HAIR
    assert mask[int(round(last[1])), int(round(last[0]))]
    assert 299 - 6 < last[1] <= 299  # within one step of the last hair row
    assert np.allclose(path.points[:, 0], 250.0)


def test_max_length_left_image_and_stalled() -> None:
    flow = exact_flow(constant(0.0), full_mask())  # horizontal, goes +x by default
    short = trace_path(flow, (10.0, 200.0), PathParams(max_length_px=60.0))
    assert short.stop_reason is StopReason.MAX_LENGTH and len(short.points) == 11
    edge = trace_path(flow, (10.0, 200.0), PathParams(max_length_px=5000.0))
    assert edge.stop_reason is StopReason.LEFT_IMAGE and edge.points[-1][0] > 639.5 - 6
    weak = exact_flow(constant(0.0), full_mask(), coherence=0.01)
    assert trace_path(weak, (10.0, 200.0)).stop_reason is StopReason.STALLED


def test_stops_on_a_sharp_turn() -> None:
    theta = lambda x, y: np.where(x < 300, 0.0, np.pi / 2)  # noqa: E731 - flow bends by 90 deg
    flow = exact_flow(theta, full_mask())
    path = trace_path(flow, (100.0, 100.0), PathParams(max_turn_rad=math.radians(45)))
    assert path.stop_reason is StopReason.SHARP_TURN
    assert 294 <= path.points[-1][0] < 300 + 6


def test_initial_direction_goes_down_and_flip_reverses() -> None:
    flow = exact_flow(constant(np.radians(60)), full_mask())
    down = trace_path(flow, (300.0, 200.0), PathParams(max_length_px=60.0))
    up = trace_path(flow, (300.0, 200.0), PathParams(max_length_px=60.0), flip=True)
    assert down.points[-1][1] > 200.0 + 40 and up.points[-1][1] < 200.0 - 40
    # With a crown given, the stroke starts away from it: here the crown is below-right.
    away = initial_direction(flow, (300.0, 200.0), crown=(400.0, 380.0))
    assert away[1] < 0 and away[0] < 0


def test_straighter_variant_is_straighter_and_less_aligned() -> None:
    theta_fn = wavy_field(amplitude=0.6, wavelength=100.0)
    flow = exact_flow(theta_fn, full_mask())
    starts = [(120.0, 10.0), (320.0, 10.0), (520.0, 10.0)]
    by_s = {}
    for s in (0.0, 0.5, 0.8):
        paths = [trace_path(flow, p, PathParams(integrator="rk4", straightness=s)) for p in starts]
        by_s[s] = (
            np.mean([straightness(p.points) for p in paths]),
            np.mean([flow_alignment(p.points, theta_fn) for p in paths]),
        )
    assert by_s[0.0][0] < by_s[0.5][0] < by_s[0.8][0]
    assert by_s[0.0][1] > by_s[0.5][1] > by_s[0.8][1] > 0.85
    line = trace_path(flow, starts[0], PathParams(straightness=1.0)).points
    assert straightness(line) == pytest.approx(1.0, abs=1e-12)


def bent_band(half_width: float = 15.0) -> tuple[np.ndarray, ThetaFn]:
    """A band of hair falling straight down to y = 200, then at 45 deg down-right, flow along it."""
    ys, xs = np.mgrid[0 : SHAPE[0], 0 : SHAPE[1]].astype(np.float64)
    across = ((xs - 320.0) - (ys - 200.0)) / math.sqrt(2.0)  # distance from the diagonal's axis
    mask = ((np.abs(xs - 320.0) <= half_width) & (ys <= 200.0)) | ((np.abs(across) <= half_width) & (ys >= 180.0))
    return mask, lambda x, y: np.where(y < 200.0, np.pi / 2, np.pi / 4)


@pytest.mark.parametrize("integrator", ["euler", "rk2"])
def test_straighter_stroke_follows_the_hair_round_a_bend(integrator: str) -> None:
    # The low-passed heading lags the flow round the bend and used to carry the stroke off the
    # band's outer edge there (37 of the 95 points); the hair edge now wins over straightness.
    mask, theta_fn = bent_band()
    flow = exact_flow(theta_fn, mask)
    plain = trace_path(flow, (320.0, 20.0), PathParams(integrator=integrator))
    straighter = trace_path(flow, (320.0, 20.0), PathParams(integrator=integrator, straightness=0.8))
    assert plain.stop_reason is StopReason.LEFT_IMAGE  # the band runs out of the image
    assert straighter.stop_reason is StopReason.LEFT_IMAGE
    assert len(straighter.points) >= len(plain.points) - 3
    cols, rows = np.rint(straighter.points).astype(int).T
    assert mask[rows, cols].all()
    u = tangents(straighter.points)
    assert np.min(np.sum(u[1:] * u[:-1], axis=1)) >= math.cos(math.pi / 4) - 1e-9


def test_straighter_stroke_still_stops_where_the_flow_leaves_the_hair() -> None:
    mask = np.zeros(SHAPE, bool)
    mask[50:300, 200:400] = True
    flow = exact_flow(constant(np.pi / 2), mask)  # straight down, off the bottom edge
    plain = trace_path(flow, (300.0, 60.0))
    straighter = trace_path(flow, (300.0, 60.0), PathParams(integrator="rk2", straightness=0.8))
    assert straighter.stop_reason is plain.stop_reason is StopReason.LEFT_HAIR
    np.testing.assert_allclose(straighter.points, plain.points, atol=1e-9)


def test_rk4_keeps_to_a_circle_better_than_euler() -> None:
    cx, cy, radius = 320.0, 240.0, 120.0
    flow = exact_flow(swirl_field(cx, cy), full_mask())
    params = dict(max_length_px=600.0, max_turn_rad=math.radians(20))
    drift = {}
    for integrator in ("euler", "rk4"):
        path = trace_path(flow, (cx, cy - radius), PathParams(integrator=integrator, **params))
        r = np.hypot(path.points[:, 0] - cx, path.points[:, 1] - cy)
        drift[integrator] = np.max(np.abs(r - radius))
    assert drift["rk4"] < 1.0 < drift["euler"]
    assert drift["rk4"] < drift["euler"] / 5


def test_start_must_be_on_the_hair_and_params_are_checked() -> None:
    mask = np.zeros(SHAPE, bool)
    mask[100:200, 100:200] = True
    flow = exact_flow(constant(0.3), mask)
    with pytest.raises(ValueError, match="not on the hair"):
        trace_path(flow, (50.0, 50.0))
    with pytest.raises(ValueError, match="integrator"):
        PathParams(integrator="rk45")
    with pytest.raises(ValueError, match="straightness"):
        PathParams(straightness=1.5)
