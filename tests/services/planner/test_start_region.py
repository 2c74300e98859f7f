"""The planner's side of the can-start region: its probes (start_grid.py) and how a region answers clicks."""

from __future__ import annotations

import numpy as np
import pytest

from common.messages import REGION_OK, REGION_REFUSED, REGION_UNKNOWN, PathProbes, PathRegion, PathRequest, SessionRequest
from services.planner.planning_desk import DeskSettings, PlanningDesk
from services.planner.start_grid import cell_starts
from services.planner.start_region import RegionSettings

from .test_planning_desk import T0, frame, mask_of, scene  # noqa: F401  (scene: a fixture)


def test_each_cell_starts_at_its_usable_pixel_nearest_its_centre():
    usable = np.zeros((40, 60), bool)
    usable[5:15, 2:8] = True  # cell (0, 0) of 20 px: its centre (10, 10) is outside, the nearest is x=7
    usable[25:30, 45:50] = True  # cell (1, 2)
    starts = cell_starts(usable, 20)
    assert set(starts) == {(0, 0), (1, 2)}
    assert starts[(0, 0)] == (7.0, 10.0)
    assert starts[(1, 2)] == (49.0, 29.0)
    assert cell_starts(np.zeros((40, 60), bool), 20) == {}


@pytest.fixture()
def desk(scene):  # noqa: F811
    d = PlanningDesk(DeskSettings(field_hz=1000.0, region=RegionSettings(cell_px=40, every_s=2.0, timeout_s=60.0)))
    d.add_frame(frame(scene, 20, T0))
    d.add_mask(mask_of(scene, 20, T0))
    assert d.refresh()
    return d


def _probes(desk: PlanningDesk, now: float) -> PathProbes:
    probes = desk.probes(now)
    assert probes is not None
    return PathProbes.decode(probes.encode())  # what the trajectory service gets


def test_probes_cover_the_hair_with_the_paths_a_click_gets(desk, scene):  # noqa: F811
    probes = _probes(desk, 100.0)
    mask = scene[1]
    assert (probes.frame_seq, probes.cell_px) == (20, 40)
    cells = {(int(y) // 40, int(x) // 40) for x, y in probes.starts}
    hair_cells = {(r, c) for r in range(12) for c in range(16) if mask[r * 40:(r + 1) * 40, c * 40:(c + 1) * 40].mean() >= 0.25}
    assert len(cells) == len(probes.starts) and len(cells) >= 0.8 * len(hair_cells), "one probe per cell, most hair cells probed"
    for (x, y), path in zip(probes.starts, probes.paths()):
        click = desk.answer(PathRequest(request_id="c", x=float(x), y=float(y)))
        assert click.ok and np.allclose(click.points, path), "the probe's path is the click's"


def test_a_new_sweep_goes_once_the_last_is_complete_or_timed_out(desk):
    first = _probes(desk, 100.0)
    assert desk.probes(101.0) is None, "the first is out"
    partial = _region(first, [REGION_OK] + [REGION_UNKNOWN] * (len(first.starts) - 1), complete=False)
    desk.add_region(partial, 103.0)
    assert desk.probes(103.0) is None, "still out: not complete"
    desk.add_region(_region(first, [REGION_OK] * len(first.starts)), 104.0)
    assert desk.probes(101.5) is None, "complete, but every_s has not passed since it went"
    second = _probes(desk, 102.5)
    assert second.probe_id != first.probe_id
    cells = lambda p: {(int(y) // 40, int(x) // 40) for x, y in p.starts}  # noqa: E731
    moved = np.abs(second.starts - first.starts).max(axis=1) if len(second.starts) == len(first.starts) else None
    assert cells(second) == cells(first) and moved is not None and np.median(moved) >= 5, "the same cells, other starts in them"
    assert desk.probes(150.0) is None and desk.probes(163.0) is not None, "a sweep never answered is replaced after timeout_s"


def _region(probes: PathProbes, state: list[int], complete: bool = True, reason: str = "the comb poses are past a joint's limit") -> PathRegion:
    state = np.array(state, np.uint8)
    why = np.where(state == REGION_REFUSED, 0, -1).astype(np.int16)
    return PathRegion(frame_stamp_ns=probes.frame_stamp_ns, frame_seq=probes.frame_seq, probe_id=probes.probe_id,
                      cell_px=probes.cell_px, starts=probes.starts, state=state, why=why, tried=np.ones(len(state), np.uint8),
                      reasons=[reason], complete=complete)


def test_a_click_in_a_refused_cell_is_answered_at_once_with_why_and_one_in_a_yes_cell_starts_where_it_was_checked(desk):
    probes = _probes(desk, 100.0)
    state = [REGION_REFUSED if k % 2 else REGION_OK for k in range(len(probes.starts))]
    desk.add_region(_region(probes, state), now=None)
    (rx, ry), (ox, oy) = probes.starts[1], probes.starts[0]
    refused = desk.answer(PathRequest(request_id="no", x=float(rx) + 3, y=float(ry) - 3))
    assert not refused.ok and refused.params["error"] == "cannot_start_here"
    assert "past a joint's limit" in refused.reason and "region marked on the camera view" in refused.reason
    snapped = desk.answer(PathRequest(request_id="yes", x=float(ox) + 4, y=float(oy) + 4))
    assert snapped.ok and np.allclose(snapped.points[0], (ox, oy)), "a yes cell starts where it was checked"
    assert (snapped.params["picked_x"], snapped.params["picked_y"]) == (float(ox) + 4, float(oy) + 4)
    flipped = desk.answer(PathRequest(request_id="flip", x=float(rx), y=float(ry), flip=True))
    assert flipped.ok, "the region speaks for the default direction only"
    straight = desk.answer(PathRequest(request_id="str", x=float(ox) + 4, y=float(oy) + 4, method="straight"))
    assert straight.ok and np.allclose(straight.points[0], (ox + 4, oy + 4)) and "picked_x" not in straight.params
    desk.region.s = RegionSettings(cell_px=40, max_age_s=0.0)
    assert desk.answer(PathRequest(request_id="old", x=float(rx), y=float(ry))).ok, "a region past max_age_s says nothing"


def test_a_click_in_a_yes_cell_whose_start_is_off_the_newest_hair_starts_at_the_click(desk, scene):  # noqa: F811
    """The head moved since the region's sweep: the start it checked may lie off this frame's hair,
    while the pixel the person clicked is on it. (One cell as wide as the image holds both.)"""
    probes = _probes(desk, 100.0)
    hair = scene[1].astype(bool)
    ys, xs = np.nonzero(~hair)
    off = np.array([[xs[0], ys[0]]], np.float32)
    whole = max(hair.shape)
    region = PathRegion(frame_stamp_ns=probes.frame_stamp_ns, frame_seq=probes.frame_seq, probe_id=probes.probe_id,
                        cell_px=whole, starts=off, state=np.array([REGION_OK], np.uint8), why=np.array([-1], np.int16),
                        tried=np.ones(1, np.uint8), reasons=[], complete=True)
    desk.add_region(region, now=None)
    sx, sy = (float(v) for v in probes.starts[0])
    answer = desk.answer(PathRequest(request_id="moved", x=sx, y=sy))
    assert answer.ok and np.allclose(answer.points[0], (sx, sy)), answer.reason


def test_a_click_in_a_yes_cell_gets_the_path_its_probe_checked_while_that_lies_on_the_hair(desk, scene):  # noqa: F811
    probes = _probes(desk, 100.0)
    desk.add_region(_region(probes, [REGION_OK] * len(probes.starts)), now=None)
    (ox, oy), kept = probes.starts[0], desk.region._probed[probes.probe_id]
    traced = desk.answer(PathRequest(request_id="a", x=float(ox) + 4, y=float(oy) + 4))
    assert traced.ok and np.allclose(traced.points, kept[0]), "the same frame: the same path"
    hair = scene[1].astype(bool)
    bent = np.array([[ox, oy], [ox + 2, oy + 3], [ox + 4, oy + 6]], np.float64)  # another path from the same start
    assert hair[np.round(bent[:, 1]).astype(int), np.round(bent[:, 0]).astype(int)].all()
    kept[0] = bent
    checked = desk.answer(PathRequest(request_id="b", x=float(ox) + 4, y=float(oy) + 4))
    assert checked.ok and np.allclose(checked.points, bent) and checked.stop_reason == "as_checked_by_the_region"
    ys, xs = np.nonzero(~hair)
    kept[0] = np.vstack([bent, [[xs[0], ys[0]]]])  # the head moved: its last point is off the hair now
    cut = desk.answer(PathRequest(request_id="c", x=float(ox) + 4, y=float(oy) + 4))
    assert cut.ok and np.allclose(cut.points, bent), "the checked path up to where it leaves the hair"
    kept[0] = np.array([[ox, oy], [xs[0], ys[0]]], np.float64)  # it leaves the hair at once
    retraced = desk.answer(PathRequest(request_id="d", x=float(ox) + 4, y=float(oy) + 4))
    assert retraced.ok and np.allclose(retraced.points, traced.points)


def test_a_checked_path_ends_before_the_face_even_where_only_the_way_between_two_points_meets_it(desk, scene):  # noqa: F811
    """The trajectory service refuses a path whose steps cross the face (`points_before`), so the
    click's checked path is cut there, not only at points that lie on it."""
    probes = _probes(desk, 100.0)
    desk.add_region(_region(probes, [REGION_OK] * len(probes.starts)), now=None)
    (ox, oy), kept = probes.starts[0], desk.region._probed[probes.probe_id]
    path = np.array([[ox, oy], [ox + 2, oy + 3], [ox + 4, oy + 6], [ox + 12, oy + 18]], np.float64)
    hair = scene[1].astype(bool)
    assert hair[np.round(path[:, 1]).astype(int), np.round(path[:, 0]).astype(int)].all()
    kept[0] = path
    planner = desk._planner[2]
    planner.face = np.zeros_like(hair)
    planner.face[int(oy) + 12, int(ox) + 8] = True  # a sliver between the last two points
    cut = desk.answer(PathRequest(request_id="f", x=float(ox) + 1, y=float(oy) + 1))
    assert cut.ok and cut.stop_reason == "as_checked_by_the_region" and np.allclose(cut.points, path[:3])


def test_a_session_passes_over_starts_the_region_refused(desk):
    probes = _probes(desk, 100.0)
    desk.add_region(_region(probes, [REGION_REFUSED] * len(probes.starts)), now=None)
    candidate, state = desk.next_stroke(SessionRequest(request_id="s", session_id="s1"))
    assert not candidate.ok and candidate.params["error"] == "session_ended" and state.ended
    assert state.refused > 0, "every pick was passed over, none sent to the trajectory service"


def test_a_session_picks_among_the_starts_the_region_said_yes_to(desk):
    probes = _probes(desk, 100.0)
    yes = {3, len(probes.starts) // 2}
    desk.add_region(_region(probes, [REGION_OK if k in yes else REGION_REFUSED for k in range(len(probes.starts))]), now=None)
    first, state = desk.next_stroke(SessionRequest(request_id="s1", session_id="s"))
    assert first.ok and any(np.allclose(first.points[0], probes.starts[k]) for k in yes), "a checked start, as checked"
    assert (state.next_x, state.next_y) == (float(first.points[0][0]), float(first.points[0][1]))
    second, _ = desk.next_stroke(SessionRequest(request_id="s2", session_id="s", last_path_id=first.path_id, last_outcome="done"))
    assert second.ok and not np.allclose(second.points[0], first.points[0]), "the next one elsewhere: the first is combed"
