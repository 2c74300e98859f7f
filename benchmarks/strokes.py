"""`hairbot bench strokes`: how strokes end on the running system, against the swaying simulated person.

Starts `hairbot up` on the simulated default (the person sways: `sim.motion = 1`), takes a hair
mask, picks start points at least 20 px inside the hair (`page_driver.hair_points`: 12 rows from top
to bottom, the middle of each row, then its quarters) and runs them in turn as `hairbot stroke
--start X,Y --accept` does, until `--runs` strokes have moved the arm (a start the arm cannot
comb is answered before anything moves, and counted) (`stroke_client.run_stroke`: path, preview, accept, heartbeats, wait).
From `arm/state` during each run: the peak force, the peak from a force trip on, and how far the
comb gave way (force yield).
Reports how many strokes ended done, stopped on force, stopped otherwise, or got no path or
trajectory, and each stroke's planned duration and time from Accept to its end (the median over
the strokes done is the issue's "Accept to done"; each starts where the one before left the arm). `--runs N` strokes (default 6); `--set KEY=VALUE` passes settings to `hairbot up`
(e.g. `arm_jaco.force_yield=false`, `sim.motion=0`, `sim.head_y_m=0.11` to seat the person
elsewhere). `--head-tracking`: the camera mounted, a head reference taken with the person where
the arm was set up for, then `safety.follow_head` on (`page_driver.head_tracking_sets`).
"""

from __future__ import annotations

import argparse
import collections
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from common.bus import BusSettings, open_bus
from common.messages import ArmState, HairMask

DEFAULT_RUNS = 6
NOT_RUN = ("no_path", "no_trajectory")  # answered before anything moved: the next start point is tried
MARGIN_PX = 20
WARMUP_S = 10.0  # the segmenter's first masks are slow and the smoothing settles


def _first_mask(bus, timeout_s: float = 60.0) -> np.ndarray:
    inbox = bus.inbox("hair/mask")
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        got = inbox.get(timeout=1.0)
        if got is not None and isinstance(got.message, HairMask) and got.message.mask.any():
            return got.message.mask.astype(bool)
    raise RuntimeError(f"no hair/mask with hair within {timeout_s:.0f} s")


def run_strokes(settings: BusSettings, runs: int, method: str = "image") -> list[dict]:
    """Each stroke's outcome, reason, peak force (N) and largest yield (m) on a running system."""
    from benchmarks.page_driver import hair_points
    from tools.stroke_client import run_stroke

    states: collections.deque = collections.deque(maxlen=100_000)
    with open_bus(settings, "bench_strokes", alive=False) as bus:
        bus.subscribe_raw(bus.key("arm/state"), lambda sample: states.append(ArmState.decode(sample.payload.to_bytes())))
        points = hair_points(_first_mask(bus), margin_px=MARGIN_PX, rows=12)
        results = []
        for x, y in points:
            if sum(r["outcome"] not in NOT_RUN for r in results) >= runs:
                break
            report: dict = {}
            args = argparse.Namespace(start=(float(x), float(y)), method=method, accept=True, json=True, timeout=30.0)
            run_stroke(bus, args, report)
            trajectory_id = report.get("trajectory", {}).get("trajectory_id", "")
            mine = [s for s in list(states) if trajectory_id and s.trajectory_id == trajectory_id]
            trip = next((i for i, s in enumerate(mine) if s.status == "stopping" and "force" in s.stop_reason), None)
            outcome = report["outcome"]
            results.append({
                "start": [int(x), int(y)], "outcome": outcome["outcome"], "reason": outcome["reason"],
                "duration_s": report.get("trajectory", {}).get("duration_s"), "accept_to_end_s": outcome.get("elapsed_s"),
                "peak_force_n": round(max((s.force_n for s in mine), default=0.0), 2),
                "max_yield_m": round(max((s.yield_m for s in mine), default=0.0), 4),
                # From the first force trip on: giving way should keep it under the limit + 1 N.
                "peak_after_trip_n": None if trip is None else round(max(s.force_n for s in mine[trip:]), 2),
            })
            states.clear()
            time.sleep(0.5)  # the arm publishes its idle state; the sim hair takes the stroke
    return results


def bench_command(args: argparse.Namespace) -> dict:
    from benchmarks.page_driver import SystemUnderTest, head_tracking_sets

    runs = getattr(args, "runs", None) or DEFAULT_RUNS
    sets = tuple(getattr(args, "set", None) or ())
    with tempfile.TemporaryDirectory(prefix="hairbot-bench-strokes-") as tmp:
        if getattr(args, "head_tracking", False):
            sets = (*head_tracking_sets(Path(tmp)), *sets)
        with SystemUnderTest(Path(tmp) / "logs", Path(tmp) / "ui.json", extra_sets=sets) as sut:
            time.sleep(WARMUP_S)
            results = run_strokes(sut.bus_settings(), runs)
    rows = [{"start": f"{r['start'][0]},{r['start'][1]}", "outcome": r["outcome"],
             "duration_s": "" if r["duration_s"] is None else round(r["duration_s"], 1),
             "accept_to_end_s": "" if r["accept_to_end_s"] is None else r["accept_to_end_s"], "peak_force_n": r["peak_force_n"],
             "after_trip_n": "" if r["peak_after_trip_n"] is None else r["peak_after_trip_n"],
             "max_yield_mm": round(1000 * r["max_yield_m"], 1), "reason": r["reason"][:90]} for r in results]
    after_trip = [r["peak_after_trip_n"] for r in results if r["peak_after_trip_n"] is not None]
    ends = collections.Counter("stopped: force" if r["outcome"] == "stopped" and r["reason"].startswith("force")
                               else r["outcome"] for r in results)
    executed = [r["peak_force_n"] for r in results if r["outcome"] in ("done", "stopped")]
    done_s = [r["accept_to_end_s"] for r in results if r["outcome"] == "done" and r["accept_to_end_s"] is not None]
    load = os.getloadavg()
    refused = sum(r["outcome"] in NOT_RUN for r in results)
    notes = [f"{len(results) - refused} strokes run and {refused} start points refused before moving, {MARGIN_PX} px inside the hair, image method, on `hairbot up`"
             + (f" with {', '.join(sets)}" if sets else " (simulated default: the person sways)"),
             "ends: " + ", ".join(f"{k} {v}" for k, v in sorted(ends.items())),
             f"peak force over executed strokes: median {np.median(executed):.2f} N, max {max(executed):.2f} N" if executed
             else "no stroke executed",
             f"Accept to done: median {np.median(done_s):.1f} s, max {max(done_s):.1f} s over {len(done_s)} done strokes"
             if done_s else "no stroke done",
             f"force trips: {len(after_trip)}" + (f", the largest force after one {max(after_trip):.2f} N" if after_trip else ""),
             f"load average at the end: {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} on {os.cpu_count()} CPUs"]
    return {"rows": rows, "notes": notes}

