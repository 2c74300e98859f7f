"""A combing session run from the page ("Comb my hair"): what the bridge remembers of it.

The planner picks each stroke (`session/request`, answered with a path as a click is); the stroke
session (stroke_session.py) then shows its preview and runs it exactly as a clicked one: on
Accept, or, when the person ticked "accept each stroke of this session" as they started it, by
itself once the preview has been on show for `pause_s` while the page that started the session
is still there. Pause, STOP, Esc and End session all end that. The choice lasts for this session
only: the next one starts unticked again on the page.
"""

from __future__ import annotations

from dataclasses import dataclass

from common.messages import SessionRequest, SessionState


@dataclass
class CombingRun:
    session_id: str
    accept_each: bool  # the person's accept of every stroke of this session, given as they started it
    owner: int  # the page (client id) that started it: its pings must be fresh for an accept by itself
    method: str
    pause_s: float
    last_path_id: str = ""
    last_outcome: str = ""  # how the previous answer ended: done / stopped / refused / skipped
    next_due: float | None = None  # when to ask for the next stroke (monotonic s); None while one is out or shown
    countdown_until: float | None = None  # when the stroke on show runs by itself
    paused: bool = False
    ending: bool = False  # the arm stopped a stroke: tell the planner, and end here
    state: SessionState | None = None  # the planner's newest word on it

    def request(self, request_id: str, action: str = "next") -> SessionRequest:
        return SessionRequest(request_id=request_id, session_id=self.session_id, action=action, method=self.method,
                              last_path_id=self.last_path_id, last_outcome=self.last_outcome)

    def told(self, path_id: str, outcome: str) -> None:
        self.last_path_id, self.last_outcome = path_id, outcome

    def snapshot(self) -> dict:
        s = self.state
        return {"accept_each": self.accept_each, "paused": self.paused,
                "strokes_done": 0 if s is None else s.strokes_done, "refused": 0 if s is None else s.refused,
                "neatness": [] if s is None else [round(float(v), 3) for v in s.neatness],
                "combed": 0.0 if s is None else round(s.combed, 3)}
