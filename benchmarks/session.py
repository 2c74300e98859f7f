"""`hairbot bench session`: a combing session against clicks spread over the hair, on the simulator's
ground truth.

For each style (the default scene's medium-wavy and three others), two fresh `hairbot up` runs on
that style (the person still, the hair as teased as the style's default):

- session: `hairbot session --accept-each --pause 0` in process (`session_client.run_session`,
  every preview accepted as the person's session-wide accept would), until it ends by itself;
- clicks: start points spread over the hair as `hairbot bench strokes` picks them
  (`page_driver.hair_points`, rows from top to bottom), each run as `hairbot stroke --accept`, until
  as many strokes are done as the session did (or the points run out).

Each run reports the simulated hair's ground truth (`sim/truth`: the strands' mean angle to the
groomed flow, and the share within 30 degrees of it) before and after, the strokes done and refused,
how the run ended, and its wall-clock time from the first request to the last stroke's end. The
clicks' wall-clock has no person in it: a real person's clicks and waits come on top.
`--runs N`: the session's most strokes (default 12). `--set KEY=VALUE` passes settings to `hairbot up`.
"""

from __future__ import annotations

import argparse
import collections
import tempfile
import threading
import time
from pathlib import Path

from common.bus import BusSettings, open_bus
from common.messages import SimTruth

STYLES = ("medium-wavy", "short-straight", "long-wavy", "medium-curly")
DEFAULT_MAX_STROKES = 12
WARMUP_S = 10.0
TRUTH_WAIT_S = 240.0  # the sim combs each batch of strokes into a copy of its world in the background: ~50 s on 2 loaded cores


class Truth:
    """The newest ground truth per count of strokes combed into the simulated world."""

    def __init__(self, bus):
        self.by_strokes: dict[int, SimTruth] = {}
        self._changed = threading.Condition()
        bus.subscribe_raw(bus.key("sim/truth"), lambda s: self._add(SimTruth.decode(s.payload.to_bytes())))

    def _add(self, truth: SimTruth) -> None:
        with self._changed:
            self.by_strokes[truth.strokes] = truth
            self._changed.notify_all()

    def after(self, strokes: int, timeout_s: float = TRUTH_WAIT_S) -> SimTruth | None:
        """The truth once at least `strokes` strokes are combed in (strokes that end together are
        combed in together); None if none comes in time."""
        def reached() -> list[int]:
            return [n for n in self.by_strokes if n >= strokes]

        with self._changed:
            self._changed.wait_for(reached, timeout_s)
            return self.by_strokes[min(reached())] if reached() else None


def _session(settings: BusSettings, max_strokes: int) -> dict:
    from tools.session_client import run_session

    with open_bus(settings, "bench_session", alive=False) as bus:
        truth = Truth(bus)
        before = truth.after(0)
        args = argparse.Namespace(method="image", max_strokes=max_strokes, timeout=30.0, json=True, accept_each=True, pause=0.0)
        report: dict = {}
        began = time.monotonic()
        run_session(bus, args, report, lambda preview: "run")
        wall = time.monotonic() - began
        outcomes = collections.Counter(s["outcome"]["outcome"] for s in report["strokes"])
        done = outcomes["done"]
        return {"before": before, "after": truth.after(done), "done": done, "refused": outcomes["no_trajectory"],
                "wall_s": wall, "ended": report["outcome"]["reason"]}


def _clicks(settings: BusSettings, strokes: int) -> dict:
    from benchmarks.page_driver import hair_points
    from benchmarks.strokes import MARGIN_PX, _first_mask
    from tools.stroke_client import run_stroke

    with open_bus(settings, "bench_clicks", alive=False) as bus:
        truth = Truth(bus)
        before = truth.after(0)
        done = refused = 0
        began = time.monotonic()
        for x, y in hair_points(_first_mask(bus), margin_px=MARGIN_PX, rows=12):
            if done >= strokes:
                break
            report: dict = {}
            run_stroke(bus, argparse.Namespace(start=(float(x), float(y)), method="image", accept=True, json=True, timeout=30.0), report)
            outcome = report["outcome"]["outcome"]
            done += outcome == "done"
            refused += outcome == "no_trajectory"
            time.sleep(0.5)  # as bench strokes: the sim hair takes the stroke
        wall = time.monotonic() - began
        return {"before": before, "after": truth.after(done), "done": done, "refused": refused, "wall_s": wall,
                "ended": "as many strokes as the session" if done >= strokes else "start points ran out"}


def _row(style: str, how: str, run: dict) -> dict:
    before, after = run["before"], run["after"]
    measured = before is not None and after is not None
    return {"style": style, "run": how, "done": run["done"], "refused": run["refused"],
            "misalign_before": round(before.misalignment_deg, 2) if before else "",
            "misalign_after": round(after.misalignment_deg, 2) if after else "",
            "misalign_drop": round(before.misalignment_deg - after.misalignment_deg, 2) if measured else "",
            "aligned_gain": round(after.aligned_fraction - before.aligned_fraction, 3) if measured else "",
            "wall_s": round(run["wall_s"], 1), "ended": run["ended"][:80]}


def bench_command(args: argparse.Namespace) -> dict:
    from benchmarks.page_driver import SystemUnderTest

    max_strokes = getattr(args, "runs", None) or DEFAULT_MAX_STROKES
    sets = tuple(getattr(args, "set", None) or ())
    rows = []
    with tempfile.TemporaryDirectory(prefix="hairbot-bench-session-") as tmp:
        for style in STYLES:
            extra = (f"sim.style={style}", "sim.motion=0", *sets)
            with SystemUnderTest(Path(tmp) / f"{style}-session", Path(tmp) / "ui.json", extra_sets=extra) as sut:
                time.sleep(WARMUP_S)
                session = _session(sut.bus_settings(), max_strokes)
            rows.append(_row(style, "session", session))
            with SystemUnderTest(Path(tmp) / f"{style}-clicks", Path(tmp) / "ui.json", extra_sets=extra) as sut:
                time.sleep(WARMUP_S)
                clicks = _clicks(sut.bus_settings(), session["done"])
            rows.append(_row(style, "clicks", clicks))
    pairs = [(rows[k], rows[k + 1]) for k in range(0, len(rows), 2)]
    as_good = sum(1 for s, c in pairs if s["misalign_drop"] != "" and c["misalign_drop"] != "" and s["misalign_drop"] >= c["misalign_drop"])
    faster = sum(1 for s, c in pairs if s["wall_s"] < c["wall_s"])
    notes = [f"session: hairbot session --accept-each --pause 0 (at most {max_strokes} strokes) until it ends by itself; clicks: "
             "start points spread over the hair (12 rows from the top, the middle, then the quarters) until as many strokes are done",
             "misalign: the simulated strands' mean angle to the groomed flow (degrees; a drop is neater), aligned: the share within 30 degrees",
             f"the session lowered the misalignment at least as much as the clicks on {as_good} of {len(pairs)} styles, "
             f"in less wall-clock time on {faster} of {len(pairs)} (the clicks' time has no person clicking in it)"]
    return {"rows": rows, "notes": notes}
