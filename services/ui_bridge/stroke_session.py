"""One stroke at a time, from the click to the arm's last event: what goes on the bus, what the page says.

Pure: no bus, no web. The bridge feeds it the page's choices and the bus's answers, publishes the
(topic, message) pairs it returns and shows `snapshot()` on every page. Phases:

  pick      waiting for a start point
  planning  a PathRequest is out: waiting for the planner's path, then the trajectory preview
  review    a preview is shown: Accept or Try another point
  running   the arm runs the accepted stroke; a heartbeat goes out every tick while the page that
            accepted it keeps pinging. When its pings lapse the heartbeats pause, and the arm's own
            watchdog stops it 0.5 s after the last one; a page that closed its socket, or stays
            silent past `ping_give_up_s`, is also sent a STOP outright.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from common.messages import (
    ArmEvent,
    Decision,
    Heartbeat,
    PathCandidate,
    PathRequest,
    SessionState,
    Stop,
    TrajectoryPreview,
    UserSettings,
    trajectory_hash,
)
from common.wire import Message
from services.ui_bridge.comb_projection import project_to_pixels
from services.ui_bridge.combing_run import CombingRun
from services.ui_bridge.shown_views import ShownView, start_point_refusal

Out = list[tuple[str, Message]]
SOURCE = "ui"
STOP_REASON = "STOP pressed on the web page"
LAPSE_REASON = "the web page that accepted the stroke lost its connection to the bridge"


@dataclass(frozen=True)
class SessionTiming:
    """Seconds. The planner answers in tens of ms and IK in hundreds; these only catch a silent service."""

    plan_timeout_s: float = 3.0  # click to the planner's path
    preview_timeout_s: float = 5.0  # path to the trajectory preview
    start_timeout_s: float = 3.0  # Accept to the arm's "started"
    ping_lapse_s: float = 0.3  # the accepting page pings every 0.1 s; the arm's watchdog is 0.5 s
    ping_give_up_s: float = 1.0  # past the watchdog: the stroke is over, say so and send STOP
    combing_pause_s: float = 3.0  # a combing session's stroke on show runs by itself after this (with its accept)


class StrokeSession:
    def __init__(self, timing: SessionTiming | None = None, new_id: Callable[[], str] = lambda: uuid.uuid4().hex[:12]):
        self.timing, self._new_id = timing or SessionTiming(), new_id
        self.phase = "pick"
        self.notice, self.level = "Pick a start point on the hair.", "info"
        self.request: PathRequest | None = None
        self.click_id = ""  # the page's own id of the click that made `request` (for its latency metric)
        self.last_pick = ""  # the page's id of the latest pick taken in, planned or refused: what `notice` answers
        self.candidate: PathCandidate | None = None
        self.preview: TrajectoryPreview | None = None
        self.preview_px: np.ndarray | None = None
        self.stroke_id = ""  # the last stroke accepted here, kept after it ends to explain its end
        self.accepted_by: int | None = None  # the page (client id) whose pings keep the stroke alive
        self.started = False
        self.version = 0  # bumped on every change the page should see
        self._since = 0.0  # when the current wait began (monotonic s)
        self.awaiting = ""  # the request id whose path is awaited (a click's, or a combing session's)
        self.combing: CombingRun | None = None
        self.combing_summary = ""  # how the last combing session ended
        self._last_combing = ""  # its id, for the planner's last word on it

    def planning_since(self) -> float | None:
        """When the pick now waiting for its path and preview was made (monotonic s); None when none is."""
        return self._since if self.phase == "planning" else None

    # --- the page's choices -------------------------------------------------------------------

    def pick(self, view: ShownView | None, x: float, y: float, settings: UserSettings, now: float, click_id: str = "",
             blocked: str = "") -> Out:
        """A click or keyboard pick at pixel (x, y) of `view` (None: that frame is no longer held).
        `blocked`: why picking is not possible now (a service it needs is down), or ""."""
        self.last_pick = click_id
        if blocked:
            return self.refuse(blocked)
        if self.phase == "running":
            return self.refuse("A stroke is running: wait for it to finish, or press STOP.")
        if self.combing is not None:
            return self.refuse("A combing session picks the strokes now: End session to pick your own.")
        refusal = start_point_refusal(view, x, y)
        if refusal is not None:
            return self.refuse(refusal)
        out = self._reject_shown()
        self.request = PathRequest(request_id=self._new_id(), x=float(x), y=float(y), method=settings.method,
                                   straightness=settings.straightness, frame_seq=view.frame_seq)
        self.click_id, self.candidate, self.preview, self.preview_px = click_id, None, None, None
        self.phase, self._since, self.awaiting = "planning", now, self.request.request_id
        self._say("Planning a path from that point ...", "busy")
        return out + [("path/request", self.request)]

    def accept(self, trajectory_id: str, content_hash: str, client: int, now: float) -> Out:
        p = self.preview
        if self.phase != "review" or p is None:
            return self.refuse("There is no preview to accept: pick a start point first.")
        if trajectory_id != p.trajectory_id or content_hash != p.content_hash:
            return self.refuse("That preview was replaced by a newer one: check the preview shown now.")
        self.phase, self.stroke_id, self.accepted_by, self.started, self._since = "running", p.trajectory_id, client, False, now
        self._say("Accepted: the arm is starting the stroke.", "busy")
        return [("arm/decision", Decision(trajectory_id=p.trajectory_id, content_hash=p.content_hash, accept=True, source=SOURCE))]

    def try_another(self) -> Out:
        if self.phase == "running":
            return self.refuse("A stroke is running: wait for it to finish, or press STOP.")
        run, shown = self.combing, self.preview if self.phase == "review" else None
        out = self._reject_shown()
        if run is not None:  # skip it: the planner picks another
            if shown is not None:
                run.told(shown.path_id, "skipped")
            run.next_due, run.countdown_until = 0.0, None
            self._to_pick("Skipped: choosing another stroke ...", "busy")
            return out
        self._to_pick("Pick another start point on the hair.", "info")
        return out

    def stop(self) -> Out:
        """STOP: the Stop message first, whatever the phase; a preview on show is rejected too, and
        a combing session ends."""
        out: Out = [("arm/stop", Stop(reason=STOP_REASON, source=SOURCE))]
        was_running = self.phase == "running"
        out += self._reject_shown()
        if self.combing is not None:
            out += self._end_combing("ended with STOP")
        self._to_pick("STOP sent: the arm is stopping." if was_running else "STOP sent: the arm holds still.", "stop")
        return out

    # --- a combing session: the planner picks each stroke (combing_run.py) ---------------------

    def start_combing(self, settings: UserSettings, accept_each: bool, client: int, now: float, blocked: str = "") -> Out:
        """"Comb my hair": `accept_each` is the person's accept of every stroke of this session."""
        if blocked:
            return self.refuse(blocked)
        if self.phase == "running":
            return self.refuse("A stroke is running: wait for it to finish, or press STOP.")
        if self.combing is not None:
            return self.refuse("A combing session is on already.")
        out = self._reject_shown()
        self.combing = CombingRun(self._new_id(), bool(accept_each), client, settings.method, self.timing.combing_pause_s)
        self.combing_summary, self._last_combing = "", self.combing.session_id
        return out + self._ask_next(now)

    def pause_combing(self) -> Out:
        run = self.combing
        if run is None or not run.accept_each:
            return self.refuse("There is no combing session running by itself to pause.")
        run.paused = True
        self._say("Paused: Accept runs the stroke shown, Resume goes on by itself, End session stops." if self.phase == "review"
                  else "Paused: the session waits after this stroke; Resume goes on, End session stops.", "info")
        return []

    def resume_combing(self, now: float) -> Out:
        run = self.combing
        if run is None or not run.paused:
            return self.refuse("There is no paused combing session.")
        run.paused = False
        if self.phase == "review":
            run.countdown_until = now + run.pause_s
            self._say(self._countdown_text(), "info")
        else:
            self._say("Resumed.", "busy")
        return []

    def end_combing(self) -> Out:
        if self.combing is None:
            return self.refuse("There is no combing session to end.")
        if self.phase == "running":
            return self.refuse("A stroke is running: wait for it to finish, or press STOP.")
        out = self._reject_shown() + self._end_combing("ended by the person")
        self._to_pick("Combing session ended. Pick a start point, or Comb my hair again.", "info")
        return out

    def on_session_state(self, state: SessionState) -> None:
        if self.combing is not None and state.session_id == self.combing.session_id:
            self.combing.state = state
            self.version += 1
        elif state.session_id == self._last_combing and state.ended and state.summary:
            self.combing_summary = state.summary
            self.version += 1

    def _ask_next(self, now: float) -> Out:
        run = self.combing
        req = run.request(self._new_id())
        self.request, self.candidate, self.preview, self.preview_px, self.click_id = None, None, None, None, ""
        self.phase, self._since, self.awaiting = "planning", now, req.request_id
        run.next_due, run.countdown_until = None, None
        self._say("Choosing the next stroke, where the hair looks least neat ...", "busy")
        return [("session/request", req)]

    def _end_combing(self, why: str) -> Out:
        run, self.combing = self.combing, None
        self.combing_summary = f"The combing session {why}."
        return [("session/request", run.request(self._new_id(), action="end"))]

    def _countdown_text(self) -> str:
        return (f"This stroke runs by itself in {self.combing.pause_s:g} s (you accepted each stroke of this session): "
                "Pause, STOP or Esc stops that.")

    # --- the bus's answers --------------------------------------------------------------------

    def on_candidate(self, c: PathCandidate) -> None:
        if self.phase != "planning" or not self.awaiting or c.request_id != self.awaiting:
            return  # an answer to someone else's request, or to one already given up
        if self.combing is not None and self.request is None:  # the combing session's next stroke
            if not c.ok:
                self.combing, self.combing_summary = None, c.reason[:1].upper() + c.reason[1:]
                ended = c.params.get("error") == "session_ended"
                self._to_pick(self.combing_summary if ended else f"The combing session stopped: {c.reason}", "done" if ended else "error")
                return
            self.request = PathRequest(request_id=c.request_id, x=float(c.points[0][0]), y=float(c.points[0][1]),
                                       method=c.method, frame_seq=c.frame_seq)
        if not c.ok:
            self._to_pick(f"No path from that point: {c.reason}", "error")
            return
        self.candidate = c
        self._say("Path planned: preparing the arm's motion ...", "busy")

    def on_preview(self, p: TrajectoryPreview, view: ShownView | None, now: float) -> None:
        """`view`: the frame the request was made on, to project the comb poses into its image."""
        if self.phase != "planning" or self.request is None or p.request_id != self.request.request_id:
            return
        run = self.combing
        if not p.ok:  # the path stays on show, so the person sees which one the arm cannot do
            if run is not None:
                run.told(p.path_id, "refused")
                run.next_due = now
                self._to_pick(f"The arm cannot comb that one ({p.reason}): choosing another ...", "busy", keep_path=True)
                return
            self._to_pick(f"The arm cannot comb along that path ({p.reason}). Pick another start point.", "error", keep_path=True)
            return
        if trajectory_hash(p.trajectory_id, p.dt, p.q, p.comb_poses) != p.content_hash:
            damaged = "The motion preview arrived damaged (its content hash does not match)."
            if run is not None:
                run.told(p.path_id, "skipped")
                run.next_due = now
                self._to_pick(f"{damaged} Choosing another stroke ...", "error")
                return
            self._to_pick(f"{damaged} Pick the point again.", "error")
            return
        self.preview, self.phase, self._since = p, "review", now
        self.preview_px = project_to_pixels(p.comb_poses[:, :3, 3], view.K, view.T_base_cam) if view is not None and len(p.comb_poses) else None
        if run is not None and run.accept_each and not run.paused:
            run.countdown_until = now + run.pause_s
            self._say(self._countdown_text(), "info")
        elif run is not None:
            self._say(_with_note(p, "The session's next stroke: Accept to comb, Skip for another, or End session."), "info")
        else:
            self._say(_with_note(p, "Check the preview, then Accept to comb or Try another point."), "info")

    def on_arm_event(self, e: ArmEvent) -> None:
        if not self.stroke_id or e.trajectory_id != self.stroke_id:
            return
        running, run = self.phase == "running", self.combing
        if e.event == "started" and running:
            self.started = True
            self._say("Combing ... press STOP (or Esc) to stop at any moment.", "busy")
        elif e.event == "done" and running:
            if run is not None:
                run.told(self.preview.path_id if self.preview else "", "done")
                run.next_due = 0.0  # at the next tick, on the newest frame
                self._to_pick("Stroke done: choosing the next one ...", "done")
                return
            self._to_pick("Stroke done. Pick the next start point.", "done")
        elif e.event in ("stopped", "rejected", "fault"):
            words = {"stopped": "The stroke stopped", "rejected": "The arm refused the stroke", "fault": "The arm reported a fault"}
            text, level = f"{words[e.event]}: {e.reason or 'no reason given'}.", "stop" if e.event == "stopped" else "error"
            if running and run is not None:  # the person or the arm said stop: the session stops too
                run.told(self.preview.path_id if self.preview else "", "stopped")
                run.ending = True
                text += " The combing session ended with it."
            if running:
                self._to_pick(text, level)
            elif self.phase == "pick":  # after STOP here: now the arm's own words; never wipe a newer pick
                self._say(text, level)

    @property
    def watched_client(self) -> int | None:
        """The page whose pings `tick` needs: the one that accepted the running stroke, else the one
        that started the combing session."""
        if self.accepted_by is not None:
            return self.accepted_by
        return self.combing.owner if self.combing is not None else None

    def tick(self, now: float, ping_age_s: float | None) -> Out:
        """Every heartbeat period. `ping_age_s`: since the last message of `watched_client`, None if it left."""
        t = self.timing
        run = self.combing
        if run is not None and self.phase != "running":
            if run.ending:
                out = self._end_combing("ended with the stroke the arm stopped")
                self.version += 1
                return out
            if ping_age_s is None or ping_age_s > t.ping_give_up_s:
                out = self._reject_shown() + self._end_combing("ended: the page that started it lost its connection")
                self._to_pick(self.combing_summary, "error")
                return out
            if self.phase == "pick" and run.next_due is not None and now >= run.next_due and not run.paused:
                return self._ask_next(now)
            if (self.phase == "review" and run.accept_each and not run.paused and run.countdown_until is not None
                    and now >= run.countdown_until and ping_age_s <= t.ping_lapse_s):
                p = self.preview  # the accept the person gave for each stroke of this session, for exactly this one
                return self.accept(p.trajectory_id, p.content_hash, run.owner, now)
        if self.phase == "planning":
            if self.candidate is None and now - self._since > t.plan_timeout_s:
                self._to_pick(f"The planner did not answer within {t.plan_timeout_s:g} s. Is it running?", "error")
            elif now - self._since > t.plan_timeout_s + t.preview_timeout_s:
                self._to_pick(f"No motion preview came within {t.preview_timeout_s:g} s. Is the trajectory service running?", "error")
            if self.phase == "pick" and self.combing is not None:
                notice = self.notice
                out = self._end_combing("stopped")
                self._say(f"{notice} The combing session stopped.", "error")
                return out
            return []
        if self.phase != "running":
            return []
        if ping_age_s is None or ping_age_s > t.ping_give_up_s:
            self._to_pick("This page lost its connection during the stroke, so the arm was told to stop.", "error")
            return [("arm/stop", Stop(reason=LAPSE_REASON, source=SOURCE))]
        if ping_age_s > t.ping_lapse_s:
            return []  # no proof the page is alive: no heartbeat; the arm stops itself after 0.5 s of this
        if not self.started and now - self._since > t.start_timeout_s:
            self._to_pick(f"The arm did not start the stroke within {t.start_timeout_s:g} s, so it was told to stop.", "error")
            return [("arm/stop", Stop(reason=f"the arm did not start within {t.start_timeout_s:g} s of Accept", source=SOURCE))]
        return [("ui/heartbeat", Heartbeat(source=SOURCE, trajectory_id=self.stroke_id))]

    # --- what the page shows ------------------------------------------------------------------

    def snapshot(self) -> dict:
        req, p = self.request, self.preview
        return {
            "type": "session", "phase": self.phase, "notice": self.notice, "level": self.level,
            "request": None if req is None else {"x": req.x, "y": req.y, "frame_seq": req.frame_seq, "click_id": self.click_id,
                                                 "method": req.method},
            "path": None if self.candidate is None else _points(self.candidate.points),
            "preview": None if p is None else {
                "trajectory_id": p.trajectory_id, "content_hash": p.content_hash, "duration_s": p.duration_s,
                "peak_comb_speed": p.peak_comb_speed, "expected_force_n": p.expected_force_n,
                "unreachable": len(p.unreachable), "comb_px": None if self.preview_px is None else _points(self.preview_px)},
            "stroke_id": self.stroke_id, "running": self.phase == "running", "answers": self.last_pick,
            "combing": None if self.combing is None else self.combing.snapshot(), "combing_summary": self.combing_summary,
        }

    # --- internals ----------------------------------------------------------------------------

    def _reject_shown(self) -> Out:
        p = self.preview
        if self.phase != "review" or p is None:
            return []
        return [("arm/decision", Decision(trajectory_id=p.trajectory_id, content_hash=p.content_hash, accept=False, source=SOURCE))]

    def _to_pick(self, text: str, level: str, keep_path: bool = False) -> None:
        self.phase, self.accepted_by, self.awaiting = "pick", None, ""
        if not keep_path:
            self.request, self.candidate = None, None
        self.preview, self.preview_px = None, None
        self._say(text, level)

    def _say(self, text: str, level: str) -> None:
        self.notice, self.level = text, level
        self.version += 1

    def refuse(self, text: str) -> Out:
        """Say why nothing was sent, and send nothing."""
        self._say(text, "error")
        return []


def _points(points: np.ndarray) -> list[list[float]]:
    return np.round(np.asarray(points, dtype=np.float64), 1).tolist()


def _with_note(p: TrajectoryPreview, text: str) -> str:
    """`text`, after what an ok preview notes (e.g. a stroke shorter than its path), if anything."""
    return f"{p.reason[:1].upper()}{p.reason[1:]}. {text}" if p.reason else text
