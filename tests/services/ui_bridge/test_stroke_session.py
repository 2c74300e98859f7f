"""The stroke's state machine: what goes on the bus for each choice and answer, and what the page is told."""

import pytest

from common.messages import Decision, Heartbeat, PathRequest, Stop, UserSettings
from services.ui_bridge.stroke_session import (
    LAPSE_REASON,
    STOP_REASON,
    SessionTiming,
    StrokeSession,
)
from tests.services.ui_bridge.session_samples import (
    OFF_HAIR,
    ON_HAIR,
    candidate,
    event,
    preview,
    view,
)

SETTINGS = UserSettings(method="straight", straightness=0.3)


def topics(out):
    return [t for t, _ in out]


def reviewing(now=0.0):
    """A session showing a preview, and the request that made it."""
    s = StrokeSession()
    out = s.pick(view(), *ON_HAIR, SETTINGS, now, click_id="c1")
    req = out[-1][1]
    s.on_candidate(candidate(req))
    s.on_preview(preview(req), view(), now)
    assert s.phase == "review"
    return s, req


def running(now=0.0):
    s, req = reviewing(now)
    s.accept("traj1", preview(req).content_hash, client=7, now=now)
    return s


def test_a_click_off_the_hair_says_so_and_sends_nothing():
    s = StrokeSession()
    assert s.pick(view(), *OFF_HAIR, SETTINGS, 0.0) == []
    assert s.phase == "pick" and s.level == "error" and "not on the hair" in s.notice


def test_the_snapshot_names_the_pick_its_notice_answers_refused_or_planned():
    """The page tells a notice about its latest click from one about the click before."""
    s = StrokeSession()
    s.pick(view(), *OFF_HAIR, SETTINGS, 0.0, click_id="c1")
    assert s.snapshot()["answers"] == "c1" and "not on the hair" in s.notice
    s.pick(view(), *ON_HAIR, SETTINGS, 0.0, click_id="c2")
    assert s.snapshot()["answers"] == "c2" and s.phase == "planning"


def test_a_click_on_a_frame_no_longer_held_sends_nothing():
    s = StrokeSession()
    assert s.pick(None, *ON_HAIR, SETTINGS, 0.0) == []
    assert "too old" in s.notice


def test_a_click_on_the_hair_asks_the_planner_about_that_frame_with_the_user_settings():
    s = StrokeSession()
    out = s.pick(view(seq=42), *ON_HAIR, SETTINGS, 0.0, click_id="c9")
    assert topics(out) == ["path/request"]
    req = out[0][1]
    assert isinstance(req, PathRequest)
    assert (req.x, req.y, req.frame_seq, req.method, req.straightness) == (*ON_HAIR, 42, "straight", 0.3)
    assert s.phase == "planning"
    snap = s.snapshot()
    assert snap["request"]["click_id"] == "c9" and snap["path"] is None


def test_path_then_preview_shows_the_preview_with_its_projection():
    s, _ = reviewing()
    snap = s.snapshot()
    assert snap["phase"] == "review"
    assert snap["path"][0] == [ON_HAIR[0], ON_HAIR[1]]
    p = snap["preview"]
    assert p["trajectory_id"] == "traj1" and p["duration_s"] == 2.5 and p["expected_force_n"] == 1.5
    # comb poses at (0, 0, 1), (0.02, 0.04, 1) ... through K = (f 50, c 32, 24) with the camera at the base origin
    assert p["comb_px"][:2] == [[32.0, 24.0], [33.0, 26.0]]


def test_answers_to_other_requests_are_ignored():
    s = StrokeSession()
    req = s.pick(view(), *ON_HAIR, SETTINGS, 0.0)[0][1]
    other = PathRequest(request_id="someone-else", x=1, y=1)
    s.on_candidate(candidate(other))
    s.on_preview(preview(other), view(), 0.0)
    assert s.phase == "planning" and s.candidate is None
    s.on_candidate(candidate(req))
    assert s.candidate is not None


def test_no_path_gives_the_planners_reason():
    s = StrokeSession()
    req = s.pick(view(), *ON_HAIR, SETTINGS, 0.0)[0][1]
    s.on_candidate(candidate(req, ok=False, reason="no hair mask for frame 5 yet"))
    assert s.phase == "pick" and "no hair mask for frame 5 yet" in s.notice and s.level == "error"


def test_a_refused_preview_keeps_the_path_on_show_and_says_why():
    s = StrokeSession()
    req = s.pick(view(), *ON_HAIR, SETTINGS, 0.0)[0][1]
    s.on_candidate(candidate(req))
    s.on_preview(preview(req, ok=False, reason="out of reach"), view(), 0.0)
    assert s.phase == "pick" and "out of reach" in s.notice
    assert s.snapshot()["path"] is not None and s.snapshot()["preview"] is None


def test_a_damaged_preview_is_not_shown():
    s = StrokeSession()
    req = s.pick(view(), *ON_HAIR, SETTINGS, 0.0)[0][1]
    s.on_preview(preview(req, tamper=True), view(), 0.0)
    assert s.phase == "pick" and "content hash" in s.notice and s.preview is None


def test_accept_names_exactly_the_shown_preview():
    s, req = reviewing()
    shown = preview(req)
    out = s.accept("traj1", shown.content_hash, client=3, now=1.0)
    assert topics(out) == ["arm/decision"]
    d = out[0][1]
    assert isinstance(d, Decision)
    assert (d.trajectory_id, d.content_hash, d.accept, d.source) == ("traj1", shown.content_hash, True, "ui")
    assert s.phase == "running" and s.accepted_by == 3


@pytest.mark.parametrize("tid, digest", [("traj0", None), ("traj1", "0" * 64)])
def test_accept_of_anything_but_the_shown_preview_is_refused(tid, digest):
    s, req = reviewing()
    out = s.accept(tid, digest or preview(req).content_hash, client=3, now=1.0)
    assert out == [] and s.phase == "review" and "replaced" in s.notice


def test_accept_without_a_preview_is_refused():
    s = StrokeSession()
    assert s.accept("traj1", "x", client=1, now=0.0) == [] and s.phase == "pick"


def test_try_another_point_rejects_the_preview_and_asks_for_a_point():
    s, req = reviewing()
    out = s.try_another()
    assert topics(out) == ["arm/decision"]
    d = out[0][1]
    assert (d.trajectory_id, d.content_hash, d.accept) == ("traj1", preview(req).content_hash, False)
    assert s.phase == "pick" and "another start point" in s.notice


def test_a_new_click_during_review_rejects_the_shown_preview_first():
    s, _ = reviewing()
    out = s.pick(view(), *ON_HAIR, SETTINGS, 1.0)
    assert topics(out) == ["arm/decision", "path/request"] and out[0][1].accept is False


@pytest.mark.parametrize("make", [StrokeSession, lambda: reviewing()[0], running])
def test_stop_goes_out_first_whatever_the_phase(make):
    s = make()
    out = s.stop()
    assert topics(out)[0] == "arm/stop"
    stop = out[0][1]
    assert isinstance(stop, Stop) and stop.reason == STOP_REASON == "STOP pressed on the web page" and stop.source == "ui"
    assert s.phase == "pick" and s.level == "stop"


def test_heartbeats_flow_only_while_the_accepting_page_pings():
    s = running()
    s.on_arm_event(event("started"))
    for k in range(5):
        out = s.tick(0.1 * k, ping_age_s=0.05)
        assert topics(out) == ["ui/heartbeat"]
        hb = out[0][1]
        assert isinstance(hb, Heartbeat) and hb.trajectory_id == "traj1" and hb.source == "ui"
    assert s.tick(0.6, ping_age_s=0.31) == []  # lapsed: no heartbeat, the arm's watchdog takes over
    assert s.phase == "running"
    assert topics(s.tick(0.7, ping_age_s=0.02)) == ["ui/heartbeat"]  # a hiccup shorter than the watchdog


def test_a_page_silent_past_the_watchdog_is_given_up_with_a_stop():
    s = running()
    s.on_arm_event(event("started"))
    assert s.tick(1.0, ping_age_s=0.9) == []
    out = s.tick(1.2, ping_age_s=1.01)
    assert topics(out) == ["arm/stop"] and out[0][1].reason == LAPSE_REASON
    assert s.phase == "pick" and "lost its connection" in s.notice
    assert s.tick(1.3, ping_age_s=0.0) == []  # pings that come back do not restart the stroke


def test_the_accepting_page_leaving_stops_the_stroke():
    s = running()
    assert topics(s.tick(0.1, ping_age_s=None)) == ["arm/stop"]


def test_an_arm_that_never_starts_is_told_to_stop():
    s = running(now=0.0)
    assert topics(s.tick(2.9, ping_age_s=0.0)) == ["ui/heartbeat"]
    out = s.tick(3.1, ping_age_s=0.0)
    assert topics(out) == ["arm/stop"] and "did not start" in s.notice


def test_done_ends_the_stroke_and_heartbeats():
    s = running()
    s.on_arm_event(event("started"))
    s.on_arm_event(event("done"))
    assert s.phase == "pick" and s.level == "done" and "done" in s.notice
    assert s.tick(0.1, ping_age_s=0.0) == []


def test_events_of_other_strokes_are_ignored():
    s = running()
    s.on_arm_event(event("done", trajectory_id="other"))
    assert s.phase == "running"


def test_the_arms_stop_reason_is_shown_after_stop_but_never_wipes_a_newer_pick():
    s = running()
    s.stop()
    s.on_arm_event(event("stopped", reason="STOP pressed on the web page"))
    assert s.notice == "The stroke stopped: STOP pressed on the web page." and s.level == "stop"
    s = running()
    s.stop()
    s.pick(view(), *ON_HAIR, SETTINGS, 1.0)
    s.on_arm_event(event("stopped", reason="late"))
    assert s.phase == "planning" and "late" not in s.notice


@pytest.mark.parametrize("name, words", [("stopped", "The stroke stopped: force 6.1 N over the limit 5 N."),
                                         ("rejected", "The arm refused the stroke: force 6.1 N over the limit 5 N."),
                                         ("fault", "The arm reported a fault: force 6.1 N over the limit 5 N.")])
def test_the_arms_end_of_a_stroke_in_plain_words(name, words):
    s = running()
    s.on_arm_event(event(name, reason="force 6.1 N over the limit 5 N"))
    assert s.notice == words and s.phase == "pick"


def test_clicks_while_running_are_refused():
    s = running()
    assert s.pick(view(), *ON_HAIR, SETTINGS, 1.0) == [] and s.phase == "running" and "STOP" in s.notice
    assert s.try_another() == [] and s.phase == "running"


def test_a_silent_planner_and_a_silent_trajectory_service_are_named():
    t = SessionTiming(plan_timeout_s=1.0, preview_timeout_s=2.0)
    s = StrokeSession(t)
    s.pick(view(), *ON_HAIR, SETTINGS, 0.0)
    s.tick(0.9, None)
    assert s.phase == "planning"
    s.tick(1.1, None)
    assert s.phase == "pick" and "planner did not answer" in s.notice
    s = StrokeSession(t)
    req = s.pick(view(), *ON_HAIR, SETTINGS, 0.0)[0][1]
    s.on_candidate(candidate(req))
    s.tick(2.9, None)
    assert s.phase == "planning"
    s.tick(3.1, None)
    assert "trajectory service" in s.notice


def test_every_change_the_page_must_see_bumps_the_version():
    s = StrokeSession()
    v = s.version
    s.pick(view(), *OFF_HAIR, SETTINGS, 0.0)
    assert s.version > v
    v = s.version
    s.tick(0.1, None)
    assert s.version == v
