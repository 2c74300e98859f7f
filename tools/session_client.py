"""`hairbot session`: a whole combing session from a terminal.

The planner picks each stroke's start point, where the hair looks least neat and is not yet combed
(`session/request`, a query answered with a path); the trajectory service previews the stroke, and
it runs only once that exact preview is accepted, as `hairbot stroke --accept` runs one:

- by default each stroke waits at a prompt: Enter or y runs it, n skips it (the planner picks
  another), q ends the session;
- with --accept-each (for this session only) each stroke runs by itself after a pause of --pause
  seconds, in which Enter pauses the session (then Enter goes on, q ends it).

Ctrl-C stops the arm and ends the session, and so does any stroke the arm stops (a STOP from the
page or another app, the force limit). The session also ends by itself: after --max-strokes
strokes done, when the hair in view is combed, when strokes stop making it look neater, or when no
start point is left that the arm can comb; the planner's summary is printed.

Exit status: 0 when the session ended by itself or at q; 1 when the system could not give a
stroke (no frame, no preview) or the arm stopped one; 2 for bad arguments or config; 130 after
Ctrl-C.
"""

from __future__ import annotations

import argparse
import json
import select
import sys
import time
import uuid

from common.bus import Bus, BusSettings, open_bus
from common.config import add_config_arguments, config_from_args
from common.errors import HairbotError
from common.messages import METHODS, PathCandidate, SessionRequest, SessionState, TrajectoryPreview
from tools.stroke_client import ctrl_c_stops, execute, preview_path

DEFAULT_PAUSE_S = 3.0
STATE_WAIT_S = 1.0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("session", help="comb stroke after stroke where the hair is least neat, each stroke accepted")
    p.add_argument("--accept-each", action="store_true",
                   help="for this session only: run each stroke after --pause seconds without asking (Enter pauses)")
    p.add_argument("--pause", type=float, default=DEFAULT_PAUSE_S, help="seconds between a stroke's preview and its run with --accept-each")
    p.add_argument("--max-strokes", type=int, default=12, help="the session ends after this many strokes done")
    p.add_argument("--method", choices=METHODS, default="image", help="how the planner follows the hair")
    p.add_argument("--json", action="store_true", help="print one JSON object at the end instead of text")
    p.add_argument("--timeout", type=float, default=30.0, help="seconds to wait for each path and preview")
    add_config_arguments(p)
    p.set_defaults(func=cmd_session)


def cmd_session(args: argparse.Namespace) -> int:
    ctrl_c_stops()
    if args.pause < 0 or not 1 <= args.max_strokes <= 100:
        print("hairbot session: --pause must be >= 0 and --max-strokes in 1..100", file=sys.stderr)
        return 2
    report: dict = {}
    try:
        config = config_from_args(args)
        with open_bus(config.section("bus", BusSettings), "session", alive=False) as bus:
            code = run_session(bus, args, report, TerminalChoice(args))
    except HairbotError as exc:
        print(f"hairbot session: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(report, indent=2))
    return code


class TerminalChoice:
    """Whether to run a previewed stroke: "run", "skip" or "end", asked on the terminal."""

    def __init__(self, args: argparse.Namespace):
        self.args = args

    def __call__(self, preview: TrajectoryPreview) -> str:
        if self.args.accept_each:
            _say(self.args, f"runs in {self.args.pause:.0f} s (the accept you gave for this session); Enter pauses, Ctrl-C ends")
            if not _line_within(self.args.pause):
                return "run"
            answer = _ask("paused: Enter goes on, q ends the session: ")
            return "end" if answer.startswith("q") else "run"
        answer = _ask("run this stroke? [Enter/y runs it, n skips it, q ends the session] ")
        return {"": "run", "y": "run", "n": "skip"}.get(answer[:1], "end")


def _line_within(seconds: float) -> bool:
    """Whether a line was typed within `seconds` (it is read, so it does not count for the next
    ask). A closed input (a script, < /dev/null) types nothing: such a session is paused or ended
    from the page, with a STOP, or Ctrl-C."""
    ready, _, _ = select.select([sys.stdin], [], [], seconds)
    return bool(ready) and sys.stdin.readline() != ""


def _ask(prompt: str) -> str:
    print(prompt, end="", flush=True)
    line = sys.stdin.readline()
    return line.strip().lower() if line else "q"  # the end of input ends the session


def run_session(bus: Bus, args: argparse.Namespace, report: dict, choose) -> int:
    """The whole session; fills `report` (session id, strokes, summary) and returns the exit status.
    `choose(preview)` says "run", "skip" or "end" for each runnable preview."""
    session_id = uuid.uuid4().hex[:12]
    inbox = bus.inbox("arm/trajectory", "arm/event")
    states = bus.inbox("session/state")
    report.update(session_id=session_id, strokes=[], summary="")
    last_path, last_outcome = "", ""

    def ask(action: str = "next") -> PathCandidate:
        return bus.request("session/request", SessionRequest(
            request_id=uuid.uuid4().hex[:12], session_id=session_id, action=action, method=args.method,
            max_strokes=args.max_strokes, last_path_id=last_path, last_outcome=last_outcome), PathCandidate, timeout=args.timeout)

    try:
        while True:
            try:
                path = ask()
            except (TimeoutError, HairbotError) as exc:
                return _end(args, report, "no_path", str(exc), 1)
            ended = not path.ok and path.params.get("error") == "session_ended"
            _progress(args, states, session_id, report, ended)
            if not path.ok:
                return _end(args, report, "ended" if ended else "no_path", path.reason, 0 if ended else 1)
            stroke: dict = {}
            report["strokes"].append(stroke)
            preview = preview_path(bus, inbox, path, args, stroke)
            last_path = path.path_id
            if isinstance(preview, int):
                if stroke["outcome"]["outcome"] != "no_trajectory" or "trajectory" not in stroke:
                    return _end(args, report, stroke["outcome"]["outcome"], stroke["outcome"]["reason"], 1)
                last_outcome = "refused"  # the arm cannot comb it: the planner picks elsewhere
                continue
            choice = choose(preview)
            if choice != "run":
                stroke["outcome"] = {"outcome": "skipped" if choice == "skip" else "ended", "reason": "", "completed": False}
                last_outcome = "skipped"
                if choice == "end":
                    ask("end")
                    _progress(args, states, session_id, report, ended=True)
                    return _end(args, report, "ended", "ended at your word", 0)
                continue
            code = execute(bus, inbox, preview, args, stroke)
            done = stroke["outcome"]["outcome"] == "done"
            last_outcome = "done" if done else "stopped"
            if not done:  # tell the planner, which ends the session: the arm or the person said stop
                ask()
                _progress(args, states, session_id, report, ended=True)
                return _end(args, report, "stopped", stroke["outcome"]["reason"], code)
    except KeyboardInterrupt:  # outside a stroke (execute stops the arm on its own Ctrl-C)
        last_outcome = "skipped"
        try:
            ask("end")
        except (TimeoutError, HairbotError):
            pass
        return _end(args, report, "interrupted", "Ctrl-C", 130)


def _progress(args: argparse.Namespace, states, session_id: str, report: dict, ended: bool = False) -> None:
    """Print the newest state of this session that has arrived (it is sent just before the answer,
    on another key, so it may come just after: with `ended`, wait up to a second for the last one)."""
    newest: SessionState | None = None
    deadline = time.monotonic() + (STATE_WAIT_S if ended else 0.0)
    while True:
        for state in states.drain("session/state"):
            if state.session_id == session_id:
                newest = state
        if (newest is not None and newest.ended) or not ended or time.monotonic() > deadline:
            break
        time.sleep(0.02)
    if newest is None:
        return
    report["state"] = {"strokes_done": newest.strokes_done, "refused": newest.refused,
                       "neatness": [round(float(v), 4) for v in newest.neatness], "combed": round(newest.combed, 3)}
    if newest.ended:
        report["summary"] = newest.summary
    elif len(newest.neatness):
        _say(args, f"session: {newest.strokes_done} done, neatness {newest.neatness[0]:.3f} -> {newest.neatness[-1]:.3f}, "
                   f"{100 * newest.combed:.0f} % combed; next start ({newest.next_x:.0f}, {newest.next_y:.0f})")


def _end(args: argparse.Namespace, report: dict, outcome: str, reason: str, code: int) -> int:
    report["outcome"] = {"outcome": outcome, "reason": reason}
    _say(args, f"session {outcome}: {report.get('summary') or reason}")
    return code


def _say(args: argparse.Namespace, text: str) -> None:
    if not args.json:
        print(text, flush=True)
