"""Combing sessions: where the next stroke starts, what a session remembers, and when it ends."""

from __future__ import annotations

import numpy as np

from common.messages import SessionRequest
from services.planner.combing_session import CombingSession, SessionSettings
from services.planner.hair_neatness import Neatness
from services.planner.planning_desk import PlanningDesk

from .test_planning_desk import T0, frame, mask_of, scene  # noqa: F401  (scene is a fixture)

HAIR = np.zeros((96, 96), bool)
HAIR[:, 24:72] = True


def neat(cells: list[list[float]]) -> Neatness:
    grid = np.array(cells, dtype=np.float64)
    return Neatness(float(np.nanmean(grid)), grid, 24)


def test_the_least_neat_cell_is_picked_first_at_the_hair_nearest_its_centre():
    cells = [[np.nan, 0.9, 0.5, np.nan], [np.nan, 0.3, 0.8, np.nan], [np.nan, 0.7, 0.7, np.nan], [np.nan, 0.9, 0.9, np.nan]]
    picks = CombingSession("s", 10, SessionSettings(edge_margin_px=0)).picks(neat(cells), HAIR, None)
    assert picks[:3] == [(36.0, 36.0), (60.0, 12.0), (36.0, 60.0)]  # 0.3, then 0.5, then the higher of the 0.7s
    assert len(picks) == 8


def test_picks_keep_the_comb_on_the_hair():
    """Starts lie at least edge_margin_px inside the hair: at the nearest such pixel to each cell's centre."""
    cells = [[np.nan, 0.3, 0.5, np.nan]] * 4
    picks = CombingSession("s", 10, SessionSettings(edge_margin_px=15)).picks(neat(cells), HAIR, None)
    assert picks and all(39 <= x <= 56 for x, _ in picks)  # the hair is columns 24-71
    assert picks[0] == (39.0, 12.0) and picks[4] == (56.0, 12.0)  # the 0.3 cells first (centre x 36), then the 0.5 ones (60)


def test_combed_cells_refused_starts_and_the_face_are_not_picked():
    session = CombingSession("s", 10, SessionSettings(refused_radius_px=10, edge_margin_px=0))
    cells = [[np.nan, 0.2, 0.5, np.nan], [np.nan, 0.3, 0.8, np.nan], [np.nan, 0.7, 0.7, np.nan], [np.nan, 0.9, 0.9, np.nan]]
    session.answered("a", np.array([[30.0, 0.0], [40.0, 40.0]]), 8, (36.0, 12.0))
    session.record("a", "done", 0.5, HAIR)  # its swath covers the 0.2 and 0.3 cells' centres
    session.answered("b", np.zeros((2, 2)), 8, (60.0, 12.0))
    session.record("b", "refused", 0.5, HAIR)
    face = np.zeros_like(HAIR)
    face[48:72, 24:48] = True  # the first 0.7 cell: the other one is next (0.8 after it)
    picks = session.picks(neat(cells), HAIR, face)
    assert picks[0] == (60.0, 60.0) and (36.0, 36.0) not in picks and (60.0, 12.0) not in picks
    assert all(not face[int(y), int(x)] for x, y in picks)
    assert session.strokes_done == 1 and session.refused == [(60.0, 12.0)] and session.neatness == [0.5]


def test_checked_starts_go_from_the_top_down_and_after_a_stroke_near_where_it_started():
    """Within a band, the start whose path combs the least neat hair first; once a stroke is done,
    of those worth nearly as much, the one nearest the last stroke's start (the arm moves less)."""
    session = CombingSession("s", 10, SessionSettings(band_px=48, near_share=0.8))
    cells = neat([[0.1, 0.2, 0.8, 0.1], [0.5, 0.5, 0.5, 0.5], [0.5, 0.5, 0.5, 0.5], [0.5, 0.5, 0.5, 0.5]])
    # (x, y) starts, each with a vertical path down its own column of cells: worth 1 - neatness
    starts = np.array([[84.0, 10.0], [36.0, 10.0], [12.0, 10.0], [60.0, 12.0], [12.0, 60.0]])
    paths = [np.array([[x, y], [x, y + 10.0]]) for x, y in starts]
    first = session.checked_picks(cells, HAIR, starts, paths)
    assert first == [(12.0, 10.0), (84.0, 10.0), (36.0, 10.0), (60.0, 12.0), (12.0, 60.0)], "the top band by worth, then the next"
    session.answered("a", np.array([[80.0, 30.0], [80.0, 60.0]]), 8, (80.0, 30.0))
    session.record("a", "done", 0.5, HAIR)
    after = session.checked_picks(cells, HAIR, starts, paths)
    assert after[:3] == [(84.0, 10.0), (36.0, 10.0), (12.0, 10.0)], "0.9 and 0.8 are within 0.8 of the best 0.9: nearest first"
    assert after[3:] == [(60.0, 12.0), (12.0, 60.0)], "0.2 is not: it keeps its place, and the next band comes after"


def test_a_path_is_told_once_and_only_its_own_session_counts_it():
    session = CombingSession("s", 10)
    session.begin(0.4)
    session.answered("a", np.array([[30.0, 0.0], [40.0, 40.0]]), 8, (36.0, 12.0))
    session.record("a", "done", 0.5, HAIR)
    session.record("a", "done", 0.6, HAIR)
    session.record("not-mine", "done", 0.7, HAIR)
    assert session.strokes_done == 1 and session.neatness == [0.4, 0.5]


def test_it_ends_after_its_strokes_when_combed_when_no_neater_and_when_the_arm_stopped():
    def done(session: CombingSession, k: int, score: float, points=((30.0, 0.0), (30.0, 5.0))) -> None:
        session.answered(f"p{k}", np.array(points), 4, points[0])
        session.record(f"p{k}", "done", score, HAIR)

    few = CombingSession("s", 2)
    few.begin(0.1)
    done(few, 0, 0.2)
    assert few.end_reason(HAIR) == ""
    done(few, 1, 0.3)
    assert "2 strokes done" in few.end_reason(HAIR)

    flat = CombingSession("s", 10, SessionSettings(patience=2, min_gain=0.01))
    flat.begin(0.5)
    for k, score in enumerate((0.6, 0.605, 0.606)):
        assert flat.end_reason(HAIR) == ""
        done(flat, k, score)
    assert "no neater" in flat.end_reason(HAIR)
    spreading = CombingSession("s", 10, SessionSettings(patience=2, min_gain=0.01))
    spreading.begin(0.5)
    for k, x in enumerate((30.0, 45.0, 60.0)):  # the camera sees no gain, but each combs new hair
        done(spreading, k, 0.5, points=((x, 0.0), (x, 95.0)))
    assert spreading.end_reason(HAIR) == ""

    wide = CombingSession("s", 10, SessionSettings(target_combed=0.5))
    wide.begin(0.5)
    done(wide, 0, 0.6, points=((48.0, 0.0), (48.0, 95.0)))
    assert wide.end_reason(HAIR) == ""  # 8 px of a 48 px wide head of hair: 0.17 combed
    wide.answered("w", np.array([[48.0, 0.0], [48.0, 95.0]]), 30, (48.0, 0.0))
    wide.record("w", "done", 0.7, HAIR)
    assert wide.combed_share(HAIR) > 0.6 and "is combed" in wide.end_reason(HAIR)

    unreachable = CombingSession("s", 10, SessionSettings(max_refused_in_row=2))
    for k in range(2):
        assert unreachable.end_reason(HAIR) == ""
        unreachable.answered(f"r{k}", np.zeros((2, 2)), 4, (10.0 * k, 0.0))
        unreachable.record(f"r{k}", "refused", 0.5, HAIR)
    assert "out of its reach" in unreachable.end_reason(HAIR)

    stopped = CombingSession("s", 10)
    stopped.answered("x", np.zeros((2, 2)), 4, (0.0, 0.0))
    stopped.record("x", "stopped", 0.5, HAIR)
    assert "the arm stopped" in stopped.end_reason(HAIR)


def test_the_desk_answers_a_session_with_paths_from_its_picks_until_it_ends(scene):  # noqa: F811
    desk = PlanningDesk()
    desk.add_frame(frame(scene, 3, T0))
    desk.add_mask(mask_of(scene, 3, T0))
    first, state = desk.next_stroke(SessionRequest(request_id="r1", session_id="s1", max_strokes=2))
    assert first.ok and first.request_id == "r1" and (first.frame_seq, first.frame_stamp_ns) == (3, T0)
    assert np.allclose(first.points[0], (state.next_x, state.next_y), atol=1)  # the path starts at the pick
    assert not state.ended and state.strokes_done == 0 and len(state.neatness) == 1
    second, state = desk.next_stroke(SessionRequest(request_id="r2", session_id="s1", max_strokes=2, last_path_id=first.path_id,
                                                    last_outcome="done"))
    assert second.ok and state.strokes_done == 1 and state.combed > 0
    assert np.hypot(*(second.points[0] - first.points[0])) > 10, "not where it just combed"
    ended, state = desk.next_stroke(SessionRequest(request_id="r3", session_id="s1", max_strokes=2, last_path_id=second.path_id,
                                                   last_outcome="done"))
    assert not ended.ok and ended.params["error"] == "session_ended" and "2 strokes done" in ended.reason
    assert state.ended and state.strokes_done == 2 and "2 strokes done" in state.summary
    # Another session is its own; ending one by request says so.
    other, _ = desk.next_stroke(SessionRequest(request_id="r4", session_id="s2"))
    assert other.ok
    gone, state = desk.next_stroke(SessionRequest(request_id="r5", session_id="s2", action="end"))
    assert not gone.ok and state.ended and "ended by the person" in state.summary


def test_the_desk_says_how_neat_the_ready_frame_looks(scene):  # noqa: F811
    desk = PlanningDesk()
    assert desk.neatness() is None
    desk.add_frame(frame(scene, 3, T0))
    desk.add_mask(mask_of(scene, 3, T0))
    assert desk.refresh(now=100.0)
    got = desk.neatness()
    assert got.frame_seq == 3 and 0 < got.score <= 1 and got.cells.shape == (480 // got.cell_px, 640 // got.cell_px)
    assert np.all(got.cells[:, :4] == -1) and np.all(got.cells[2:18, 6:20] > 0)  # the hair is columns 120-520
    got.check()
