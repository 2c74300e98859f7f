"""`hairbot stroke`: one stroke against the running system, for scripts and caregivers.

Asks the planner for a path from a start pixel (a `path/request` query), waits for the trajectory
service's preview of that path (`arm/trajectory`, matched by path_id), and prints both. With
--accept it sends the Decision naming exactly that trajectory_id and content_hash, sends
`ui/heartbeat` at 10 Hz while the arm runs (the driver stops the arm when they stop for 0.5 s),
and waits for the outcome on `arm/event`. Ctrl-C sends `arm/stop`.

Exit status: 0 when the preview was shown (without --accept) or the stroke completed; 1 when there
was no path or preview, the driver refused the trajectory, or the arm stopped; 2 for bad arguments
or config; 130 after Ctrl-C.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
import time
import uuid

from common.bus import Bus, BusSettings, open_bus
from common.config import add_config_arguments, config_from_args
from common.errors import HairbotError
from common.messages import (
    METHODS,
    ArmEvent,
    Decision,
    Heartbeat,
    PathCandidate,
    PathRequest,
    Stop,
    TrajectoryPreview,
)

SOURCE = "hairbot stroke"
HEARTBEAT_PERIOD_S = 0.1
STOP_GRACE_S = 30.0  # beyond the trajectory's duration: time for a stop ramp, or giving way out of the hair


def _pixel(text: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y in pixels, e.g. 320,100; got {text!r}") from None
    return x, y


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("stroke", help="plan a stroke from a start pixel; with --accept run it and wait for the outcome")
    p.add_argument("--start", required=True, type=_pixel, metavar="X,Y", help="start pixel (column, row) in the camera image")
    p.add_argument("--method", choices=METHODS, default="image", help="how the planner follows the hair")
    p.add_argument("--accept", action="store_true", help="run exactly the previewed trajectory and wait until it ends")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.add_argument("--timeout", type=float, default=30.0, help="seconds to wait for the path and for the preview")
    add_config_arguments(p)
    p.set_defaults(func=cmd_stroke)


def ctrl_c_stops() -> None:
    """Ctrl-C (SIGINT) raises KeyboardInterrupt, which stops the arm, even where whoever started
    this process ignored it: a job started in the background of a shell inherits SIGINT ignored,
    and Python then leaves it so (found when the Ctrl-C test ran under `nohup ... &`)."""
    signal.signal(signal.SIGINT, signal.default_int_handler)


def cmd_stroke(args: argparse.Namespace) -> int:
    ctrl_c_stops()
    report: dict = {}
    try:
        config = config_from_args(args)
        with open_bus(config.section("bus", BusSettings), "stroke", alive=False) as bus:
            code = run_stroke(bus, args, report)
    except HairbotError as exc:
        print(f"hairbot stroke: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # before anything was accepted: nothing to stop
        return 130
    if args.json:
        print(json.dumps(report, indent=2))
    return code


def _say(args: argparse.Namespace, text: str) -> None:
    if not args.json:
        print(text, flush=True)


def run_stroke(bus: Bus, args: argparse.Namespace, report: dict) -> int:
    """The whole exchange; fills `report` (path, trajectory, outcome) and returns the exit status."""
    inbox = bus.inbox("arm/trajectory", "arm/event")
    x, y = args.start
    request = PathRequest(request_id=uuid.uuid4().hex[:12], x=x, y=y, method=args.method)
    try:
        path: PathCandidate = bus.request("path/request", request, PathCandidate, timeout=args.timeout)
    except (TimeoutError, HairbotError) as exc:
        return _outcome(args, report, "no_path", str(exc))
    preview = preview_path(bus, inbox, path, args, report)
    if isinstance(preview, int):
        return preview
    if not args.accept:
        return _outcome(args, report, "previewed", "run again with --accept to execute it", code=0)
    return execute(bus, inbox, preview, args, report)


def preview_path(bus: Bus, inbox, path: PathCandidate, args: argparse.Namespace, report: dict) -> TrajectoryPreview | int:
    """The trajectory service's ok preview of `path`, reported and printed; or the exit status,
    with the outcome in `report`, when there is no path or no runnable preview."""
    report["path"] = {"path_id": path.path_id, "ok": path.ok, "reason": path.reason, "method": path.method,
                      "points": [[round(float(px), 1), round(float(py), 1)] for px, py in path.points],
                      "stop_reason": path.stop_reason, "compute_ms": path.compute_ms}
    if not path.ok:
        return _outcome(args, report, "no_path", path.reason)
    _say(args, f"path {path.path_id} ({path.method}, {len(path.points)} points): ({path.points[0][0]:.0f}, "
               f"{path.points[0][1]:.0f}) -> ({path.points[-1][0]:.0f}, {path.points[-1][1]:.0f}) in "
               f"{path.compute_ms:.1f} ms; ended: {path.stop_reason or '-'}")
    preview = _wait_preview(bus, inbox, path.path_id, args.timeout)
    if bus.router_lost_at is not None:
        return _outcome(args, report, "no_router", _LOST)
    if preview is None:
        return _outcome(args, report, "no_trajectory", f"no preview for path {path.path_id} within {args.timeout:.0f} s: is the trajectory service running?")
    report["trajectory"] = {"trajectory_id": preview.trajectory_id, "ok": preview.ok, "reason": preview.reason,
                            "duration_s": preview.duration_s, "samples": len(preview.q),
                            "peak_comb_speed_m_s": preview.peak_comb_speed,
                            "peak_joint_speed_rad_s": [round(float(v), 4) for v in preview.peak_joint_speed],
                            "content_hash": preview.content_hash, "unreachable": preview.unreachable}
    if not preview.ok:
        return _outcome(args, report, "no_trajectory", preview.reason)
    _say(args, f"trajectory {preview.trajectory_id}: {preview.duration_s:.1f} s, {len(preview.q)} samples, comb up to "
               f"{preview.peak_comb_speed:.3f} m/s, joints up to {max(preview.peak_joint_speed):.2f} rad/s, "
               f"hash {preview.content_hash[:12]}" + (f"; {preview.reason}" if preview.reason else ""))
    return preview


_LOST = "lost the router: is it running (`hairbot up` shows it in its table)?"


def _wait_preview(bus: Bus, inbox, path_id: str, timeout_s: float) -> TrajectoryPreview | None:
    deadline = time.monotonic() + timeout_s
    while (left := deadline - time.monotonic()) > 0 and bus.router_lost_at is None:
        got = inbox.get(timeout=min(left, 0.25))
        if got is not None and got.topic == "arm/trajectory" and got.message.path_id == path_id:
            return got.message
    return None


def _heartbeats(bus: Bus, trajectory_id: str, done: threading.Event) -> None:
    pub = bus.publisher("ui/heartbeat")
    while True:
        pub.put(Heartbeat(source=SOURCE, trajectory_id=trajectory_id))
        if done.wait(HEARTBEAT_PERIOD_S):
            return


def execute(bus: Bus, inbox, preview: TrajectoryPreview, args: argparse.Namespace, report: dict) -> int:
    """Accept exactly `preview` (its trajectory id and content hash), beat the heart while it runs,
    and wait for its end: the exit status, with the outcome in `report`. Ctrl-C stops the arm."""
    done = threading.Event()
    beating = threading.Thread(target=_heartbeats, args=(bus, preview.trajectory_id, done), daemon=True, name="heartbeat")
    beating.start()  # the first beat goes out before the accept
    started = time.monotonic()
    try:
        bus.publisher("arm/decision").put(Decision(trajectory_id=preview.trajectory_id, content_hash=preview.content_hash,
                                                   accept=True, source=SOURCE))
        _say(args, "accepted; waiting for the arm (Ctrl-C stops it)")
        event = _wait_end(bus, inbox, preview.trajectory_id, started + preview.duration_s + STOP_GRACE_S, args)
        if bus.router_lost_at is not None:
            return _outcome(args, report, "no_router", f"{_LOST} The arm stops by itself when the heartbeats stop "
                            "reaching it; check it before the next stroke.", started)
        if event is None:
            _stop(bus, "hairbot stroke saw no end of the trajectory in time")
            return _outcome(args, report, "timeout", "no done or stopped event in time: stop sent", started)
        return _outcome(args, report, event.event, event.reason, started, code=0 if event.event == "done" else 1)
    except KeyboardInterrupt:
        _stop(bus, "Ctrl-C in hairbot stroke")
        event = _wait_end(bus, inbox, preview.trajectory_id, time.monotonic() + 5.0, args)
        _outcome(args, report, "interrupted", event.reason if event else "stop sent; no answer from the arm", started)
        return 130
    finally:
        done.set()
        beating.join(1.0)


def _wait_end(bus: Bus, inbox, trajectory_id: str, deadline: float, args: argparse.Namespace) -> ArmEvent | None:
    while (left := deadline - time.monotonic()) > 0 and bus.router_lost_at is None:
        got = inbox.get(timeout=min(left, 0.25))
        if got is None or got.topic != "arm/event" or got.message.trajectory_id != trajectory_id:
            continue
        if got.message.event == "started":
            _say(args, "started")
            continue
        return got.message
    return None


def _stop(bus: Bus, reason: str) -> None:
    bus.publisher("arm/stop").put(Stop(reason=reason, source=SOURCE))


def _outcome(args: argparse.Namespace, report: dict, outcome: str, reason: str, started: float | None = None,
             code: int = 1) -> int:
    report["outcome"] = {"outcome": outcome, "reason": reason, "completed": outcome == "done"}
    if started is not None:
        report["outcome"]["elapsed_s"] = round(time.monotonic() - started, 2)
    _say(args, f"{outcome}" + (f": {reason}" if reason else "") + (f" ({report['outcome']['elapsed_s']:.1f} s)" if started is not None else ""))
    return code


if __name__ == "__main__":  # before `hairbot stroke` is registered: python -m tools.stroke_client --start X,Y
    parser = argparse.ArgumentParser(prog="hairbot")
    register(parser.add_subparsers(dest="command"))
    parsed = parser.parse_args(["stroke", *sys.argv[1:]])
    sys.exit(parsed.func(parsed))
