"""A combing session from the page: the planner picks, each stroke runs only on its accept (the
button, or the session-wide accept after the pause), and Pause, STOP, a stopped stroke and a page
that left all end the strokes running by themselves."""

from __future__ import annotations

import numpy as np

from common.messages import PathCandidate, PathRequest, SessionRequest, SessionState, UserSettings
from services.ui_bridge.stroke_session import StrokeSession
from tests.services.ui_bridge.session_samples import event, preview

SETTINGS = UserSettings()
PAGE = 3
FRESH = 0.05  # s since the page's last ping


def topics(out):
    return [t for t, _ in out]


def answer(req: SessionRequest, ok: bool = True, reason: str = "", error: str = "") -> PathCandidate:
    points = np.array([[30.0, 15.0], [32.0, 20.0]], np.float32) if ok else np.zeros((0, 2), np.float32)
    return PathCandidate(frame_stamp_ns=0, frame_seq=5, request_id=req.request_id, path_id="path1", ok=ok, reason=reason,
                         method=req.method, points=points, params={"error": error} if error else {})


def shown(accept_each: bool, now: float = 0.0) -> tuple[StrokeSession, SessionRequest]:
    """A combing session showing its first stroke's preview."""
    s = StrokeSession()
    out = s.start_combing(SETTINGS, accept_each, PAGE, now)
    assert topics(out) == ["session/request"]
    req = out[0][1]
    assert req.action == "next" and req.last_outcome == "" and s.phase == "planning"
    s.on_candidate(answer(req))
    s.on_preview(preview(PathRequest(request_id=req.request_id, x=30.0, y=15.0, frame_seq=5)), None, now)
    assert s.phase == "review"
    return s, req


def test_without_the_session_wide_accept_a_stroke_waits_for_accept_however_long():
    s, req = shown(accept_each=False)
    for t in np.arange(0.0, 60.0, 0.1):
        assert "arm/decision" not in topics(s.tick(t, FRESH))
    assert s.phase == "review"
    out = s.accept("traj1", preview(PathRequest(request_id=req.request_id, x=30.0, y=15.0, frame_seq=5)).content_hash, PAGE, 60.0)
    assert topics(out) == ["arm/decision"] and out[0][1].accept


def test_with_it_the_stroke_shown_runs_after_the_pause_exactly_as_previewed():
    s, req = shown(accept_each=True)
    assert "runs by itself in 3 s" in s.notice
    assert s.tick(2.9, FRESH) == []
    out = s.tick(3.0, FRESH)
    shown_preview = preview(PathRequest(request_id=req.request_id, x=30.0, y=15.0, frame_seq=5))
    assert topics(out) == ["arm/decision"]
    decision = out[0][1]
    assert decision.accept and (decision.trajectory_id, decision.content_hash) == ("traj1", shown_preview.content_hash)
    assert s.phase == "running" and s.accepted_by == PAGE


def test_pause_keeps_the_stroke_waiting_and_resume_counts_down_again():
    s, _ = shown(accept_each=True)
    assert s.pause_combing() == []
    assert all("arm/decision" not in topics(s.tick(t, FRESH)) for t in np.arange(0.0, 30.0, 0.1))
    s.resume_combing(30.0)
    assert s.tick(32.9, FRESH) == [] and topics(s.tick(33.0, FRESH)) == ["arm/decision"]


def test_no_accept_by_itself_when_the_page_that_started_it_is_silent_or_gone():
    s, _ = shown(accept_each=True)
    assert s.tick(3.0, 0.5) == []  # pings lapsed: no proof the person is there
    out = s.tick(3.1, None)  # the page left: the session ends
    assert topics(out) == ["arm/decision", "session/request"] and not out[0][1].accept and out[1][1].action == "end"
    assert s.combing is None and s.phase == "pick"


def test_done_asks_for_the_next_stroke_telling_how_the_last_one_ended():
    s, _ = shown(accept_each=True)
    s.tick(3.0, FRESH)
    s.on_arm_event(event("started"))
    s.on_arm_event(event("done"))
    out = s.tick(3.1, FRESH)
    assert topics(out) == ["session/request"]
    assert (out[0][1].last_path_id, out[0][1].last_outcome) == ("path1", "done") and s.phase == "planning"


def test_a_stroke_the_arm_cannot_comb_or_the_person_skips_is_told_and_another_asked_for():
    s = StrokeSession()
    req = s.start_combing(SETTINGS, True, PAGE, 0.0)[0][1]
    s.on_candidate(answer(req))
    s.on_preview(preview(PathRequest(request_id=req.request_id, x=30.0, y=15.0, frame_seq=5), ok=False, reason="out of reach"), None, 0.0)
    out = s.tick(0.1, FRESH)
    assert topics(out) == ["session/request"] and out[0][1].last_outcome == "refused"
    s.on_candidate(answer(out[0][1]))
    s.on_preview(preview(PathRequest(request_id=out[0][1].request_id, x=30.0, y=15.0, frame_seq=5)), None, 0.2)
    skipped = s.try_another()
    assert topics(skipped) == ["arm/decision"] and not skipped[0][1].accept  # the shown one is rejected
    out = s.tick(0.3, FRESH)
    assert topics(out) == ["session/request"] and out[0][1].last_outcome == "skipped"


def test_a_stopped_stroke_or_stop_ends_the_session():
    s, _ = shown(accept_each=True)
    s.tick(3.0, FRESH)
    s.on_arm_event(event("stopped", reason="force 6.0 N over the limit"))
    out = s.tick(3.1, FRESH)
    assert topics(out) == ["session/request"] and out[0][1].action == "end" and out[0][1].last_outcome == "stopped"
    assert s.combing is None and "ended" in s.notice
    assert all(s.tick(t, FRESH) == [] for t in np.arange(3.2, 10.0, 0.1))

    s, _ = shown(accept_each=True)
    out = s.stop()
    assert topics(out) == ["arm/stop", "arm/decision", "session/request"] and out[2][1].action == "end"
    assert s.combing is None and all(s.tick(t, FRESH) == [] for t in np.arange(0.0, 10.0, 0.1))


def test_the_planners_end_and_summary_are_shown_and_clicks_wait_for_the_session():
    s = StrokeSession()
    req = s.start_combing(SETTINGS, True, PAGE, 0.0)[0][1]
    assert s.pick(None, 30.0, 15.0, SETTINGS, 0.0) == [] and "End session" in s.notice
    s.on_session_state(SessionState(session_id=req.session_id, strokes_done=4, neatness=np.array([0.7, 0.72], np.float32), combed=0.4))
    assert s.snapshot()["combing"]["strokes_done"] == 4 and s.snapshot()["combing"]["combed"] == 0.4
    s.on_candidate(answer(req, ok=False, reason="the session has ended: 4 strokes done", error="session_ended"))
    assert s.combing is None and s.phase == "pick" and "4 strokes done" in s.snapshot()["combing_summary"]
    assert s.tick(1.0, FRESH) == []
