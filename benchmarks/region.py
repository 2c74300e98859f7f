"""`hairbot bench region`: does the drawn "can start here" region tell the truth, and how much of
the hair does it cover?

For each view (the default left and right), a fresh `hairbot up` on the simulated default (the
person sways, as by default): wait for the second complete `path/region` (the trajectory service's
full plan of every probe of the planner's sweep; from the second on, a cell is a no only when two
tries failed), and the hair mask of its frame. Then:
- coverage: the share of the visible hair (the mask, off the face) inside the region's cells;
- inside: `--clicks` hair pixels of the newest mask drawn at random from inside the region (the
  newest complete one at each click, as the page draws it over the live view), each planned as `hairbot stroke --start X,Y` (no --accept: the arm stays where it is, as
  the region assumed): the share that gives a preview the arm accepts (ok) is the issue's
  ">= 90 %";
- outside: as many pixels from the probed cells the region refused: the share the planner answers
  at once (the can-start region's reason, no preview) and how long the answer took.
`--clicks N` per view and side (default 20); `--set KEY=VALUE` passes settings to `hairbot up`.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from common.bus import BusSettings, open_bus
from common.messages import REGION_OK, REGION_REFUSED, HairMask, PathRegion

VIEWS = ("left", "right")
DEFAULT_CLICKS = 20
REGION_WAIT_S = 240.0
SETTLED_SWEEPS = 2  # a cell is a no once two tries failed (region_sweep.py): measured from the second sweep


class Watch:
    """The second (`complete`) and the newest complete path/region whose frame's mask came too (what
    a page shows between sweeps), and the hair masks by frame."""

    def __init__(self, bus) -> None:
        self.region: PathRegion | None = None
        self.complete: PathRegion | None = None
        self.masks: dict[int, HairMask] = {}
        self.newest: HairMask | None = None
        self.sweeps = 0
        bus.subscribe_raw(bus.key("path/region"), lambda s: self._region(PathRegion.decode(s.payload.to_bytes())))
        bus.subscribe_raw(bus.key("hair/mask"), lambda s: self._mask(HairMask.decode(s.payload.to_bytes())))

    def _region(self, msg: PathRegion) -> None:
        if msg.complete and msg.frame_seq in self.masks:  # one we can measure
            self.region = msg
            self.sweeps += 1
            if self.sweeps == SETTLED_SWEEPS:
                self.complete = msg

    def _mask(self, msg: HairMask) -> None:
        self.masks[msg.frame_seq] = msg
        self.newest = msg
        while len(self.masks) > 400:
            self.masks.pop(next(iter(self.masks)))


def cells_of(region: PathRegion, state: int, shape: tuple[int, int]) -> np.ndarray:
    """(H, W) bool: the pixels of the region's cells in `state`."""
    out = np.zeros(shape, bool)
    c = region.cell_px
    for x, y in np.floor(np.asarray(region.starts)[np.asarray(region.state) == state] / c).astype(int) * c:
        out[y : y + c, x : x + c] = True
    return out


def _click(bus, x: float, y: float) -> dict:
    from tools.stroke_client import run_stroke

    report: dict = {}
    began = time.monotonic()
    run_stroke(bus, argparse.Namespace(start=(x, y), method="image", accept=False, json=True, timeout=30.0), report)
    path = report.get("path", {})
    return {"ok": report["outcome"]["outcome"] == "previewed", "at_once": not path.get("ok", False),
            "reason": report["outcome"]["reason"], "answer_s": time.monotonic() - began,
            "path_ms": path.get("compute_ms", float("nan")), "as_checked": path.get("stop_reason") == "as_checked_by_the_region"}


def run_view(settings: BusSettings, clicks: int, rng: np.random.Generator) -> dict:
    with open_bus(settings, "bench_region", alive=False) as bus:
        watch = Watch(bus)
        deadline = time.monotonic() + REGION_WAIT_S
        while watch.complete is None and time.monotonic() < deadline:
            time.sleep(0.5)
        first = watch.complete
        if first is None:
            raise RuntimeError(f"no complete path/region with its hair mask within {REGION_WAIT_S:.0f} s")
        mask = watch.masks[first.frame_seq]
        hair = (mask.mask != 0) & (mask.face == 0)
        inside = cells_of(first, REGION_OK, hair.shape) & hair
        out = {"probes": len(first.state), "ok_probes": int((first.state == REGION_OK).sum()),
               "coverage": float(inside.sum() / max(hair.sum(), 1)), "sweep_plan_s": first.plan_ms / 1e3,
               "reasons": {first.reasons[k]: int((first.why == k).sum()) for k in range(len(first.reasons))}}
        results: dict[str, list[dict]] = {"inside": [], "outside": []}
        for side, state in (("inside", REGION_OK), ("outside", REGION_REFUSED)):
            for _ in range(clicks):
                region, m = watch.region, watch.newest  # the region over the live view, as the page draws it
                pool = np.argwhere(cells_of(region, state, hair.shape) & (m.mask != 0) & (m.face == 0))
                if len(pool) == 0:
                    break
                y, x = pool[rng.integers(len(pool))]
                results[side].append(_click(bus, float(x), float(y)))
                time.sleep(0.3)
        out |= results
    return out


def bench_command(args: argparse.Namespace) -> dict:
    from benchmarks.page_driver import SystemUnderTest

    clicks = getattr(args, "clicks", None) or DEFAULT_CLICKS
    sets = tuple(getattr(args, "set", None) or ())
    rng = np.random.default_rng(0)
    rows, notes = [], []
    with tempfile.TemporaryDirectory(prefix="hairbot-bench-region-") as tmp:
        for view in VIEWS:
            with SystemUnderTest(Path(tmp) / view, Path(tmp) / "ui.json", extra_sets=(f"sim.view={view}", *sets)) as sut:
                began = time.monotonic()
                r = run_view(sut.bus_settings(), clicks, rng)
            inside, outside = r["inside"], r["outside"]
            at_once = [c for c in outside if c["at_once"]]
            rows.append({"view": view, "probes": r["probes"], "ok_probes": r["ok_probes"], "coverage": round(r["coverage"], 3),
                         "inside_ok": f"{sum(c['ok'] for c in inside)}/{len(inside)}",
                         "outside_at_once": f"{len(at_once)}/{len(outside)}",
                         "outside_answer_s": round(float(np.median([c["answer_s"] for c in at_once])), 3) if at_once else "",
                         "inside_answer_s": round(float(np.median([c["answer_s"] for c in inside])), 2) if inside else "",
                         "first_sweep_s": round(r["sweep_plan_s"], 1), "run_s": round(time.monotonic() - began)})
            notes.append(f"{view}: refusals of the first sweep: " + "; ".join(f"{v} x {k}" for k, v in r["reasons"].items()))
            checked = [c for c in inside if c["as_checked"]]
            notes.append(f"{view}: inside, along the path the region checked: {sum(c['ok'] for c in checked)}/{len(checked)} ok; "
                         f"traced anew (the checked path left the newest hair, or its start did): "
                         f"{sum(c['ok'] for c in inside if not c['as_checked'])}/{len(inside) - len(checked)} ok")
            notes += [f"{view}: inside, not ok ({'checked path' if c['as_checked'] else 'traced anew'}): {c['reason'][:140]}"
                      for c in inside if not c["ok"]]
    total_in = sum(int(r["inside_ok"].split("/")[1]) for r in rows)
    ok_in = sum(int(r["inside_ok"].split("/")[0]) for r in rows)
    notes.insert(0, f"clicks inside the region giving a preview the arm accepts: {ok_in}/{total_in}"
                    + (f" = {ok_in / total_in:.0%}" if total_in else "") + " (issue 26: >= 90 %); coverage per view above (>= 60 %)"
                    + (f"; with {', '.join(sets)}" if sets else "; the simulated default, the person swaying"))
    return {"rows": rows, "notes": notes}
