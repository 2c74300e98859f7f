"""`hairbot bench ui`: the page as a person sees it, with every service running on this machine.

Measured in headless Chromium against `hairbot up` on the simulated default: the live view's frame
rate (beside the camera's own rate on the bus, its ceiling), and the time from a click on the hair
to the planned path, then the trajectory preview, drawn on the page (the page's own clock, from
the click event to the end of the animation frame that drew it; target: preview p95 <= 150 ms).
Also the bridge's per-frame cost: mask overlay and JPEG of a live frame.

Where a click's time goes, per stage, from the messages' own stamps (`stamp_ns`: when each was
made, on this machine's clock, as is the page's `performance.timeOrigin`): the page and the bridge
up to the path request; the planner up to its candidate; the trajectory service up to its preview
(and, from its log, how long it spent planning, waiting for a core and in each stage of
`plan_stroke`); the bus, the bridge and the page up to the preview drawn, split where the page
got the message.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import tempfile
import threading
import time
from pathlib import Path
from typing import Self

from benchmarks.cli import machine_speed_ms, percentiles_ms
from benchmarks.page_driver import (
    SyntheticCamera,
    SystemUnderTest,
    click_pixel,
    hair_points,
    launch_chromium,
    off_hair_point,
)
from common.bus import BusSettings, open_bus
from services.ui_bridge.mask_overlay import compose_view_bgr, encode_jpeg

CLICKS = 24  # with the body and skull keep-outs about a third of the default view's clicks become a preview
OUTCOMES = ("Check the preview", "cannot", "No path", "did not answer", "No motion preview", "not on the hair", "has not been found")


class _BusTap:
    """Counts camera frames and keeps the newest frame and hair mask; keeps the stamps and ids of
    every path request, path candidate and trajectory preview (`stamps`: topic -> request_id ->
    (stamp_ns, path_id, ok)), and each candidate's own compute time (`compute_ms`: request_id ->
    ms). One thread per inbox, so frames never delay the commands. The streams have a session of
    their own, closed by `close_streams` before the clicks: decoding 30 frames a second here would
    take a share of the cores that the services under test then lack."""

    def __init__(self, settings: BusSettings):
        self.settings, self.frames, self.frame, self.mask = settings, 0, None, None
        self.stamps: dict[str, dict[str, tuple[int, str, bool]]] = {"path/request": {}, "path/candidate": {}, "arm/trajectory": {}}
        self.compute_ms: dict[str, float] = {}
        self._stop, self._stop_streams = threading.Event(), threading.Event()
        self._streams_cm = None

    def __enter__(self) -> Self:
        self._cm = open_bus(self.settings, "bench_ui", alive=False)
        self._streams_cm = open_bus(self.settings, "bench_ui_streams", alive=False)
        commands, streams = self._cm.__enter__().inbox(*self.stamps), self._streams_cm.__enter__().inbox("camera/rgbd", "hair/mask")

        def watch_streams() -> None:
            while not self._stop_streams.is_set():
                got = streams.get(timeout=0.05)
                if got is None:
                    continue
                if got.topic == "camera/rgbd":
                    self.frames, self.frame = self.frames + 1, got.message
                else:
                    self.mask = got.message

        def watch_commands() -> None:
            while not self._stop.is_set():
                got = commands.get(timeout=0.05)
                if got is not None:
                    m = got.message
                    self.stamps[got.topic].setdefault(m.request_id, (m.stamp_ns, getattr(m, "path_id", ""), getattr(m, "ok", True)))
                    if got.topic == "path/candidate":
                        self.compute_ms.setdefault(m.request_id, m.compute_ms)
        self._threads = [threading.Thread(target=f, daemon=True) for f in (watch_streams, watch_commands)]
        for thread in self._threads:
            thread.start()
        return self

    def close_streams(self) -> None:
        """Stop taking frames and masks (`frames`, `frame` and `mask` keep their last values)."""
        if self._streams_cm is not None:
            self._stop_streams.set()
            self._threads[0].join(2)
            self._streams_cm.__exit__(None, None, None)
            self._streams_cm = None

    def __exit__(self, *exc) -> None:
        self.close_streams()
        self._stop.set()
        self._threads[1].join(2)
        self._cm.__exit__(*exc)


def _compose_cost(frame, mask, repeats: int = 60) -> list[float]:
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        encode_jpeg(compose_view_bgr(frame.rgb, mask.mask))
        out.append((time.perf_counter() - t) * 1e3)
    return out


def _clicks(page, points: list[tuple[int, int]]) -> tuple[dict[str, list[float]], dict[str, int], list[dict]]:
    """Click each point; the page's times to its first answer, the path and the preview, what it
    said, and per click its metrics with `click_epoch_ms` (the click on the Unix clock)."""
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    times: dict[str, list[float]] = {"t_answer": [], "t_path": [], "t_verdict": [], "t_preview": []}
    outcomes: dict[str, int] = {}
    picks = []
    origin_ms = page.evaluate("performance.timeOrigin")
    for x, y in points:
        page.wait_for_function("window.hairbot.metrics.mask === true", timeout=30_000)
        click_id = f"c{page.evaluate('Object.keys(window.hairbot.metrics.picks).length') + 1}"
        click_pixel(page, x, y)
        page.wait_for_function(f"(window.hairbot.metrics.picks['{click_id}'] || {{}}).t_answer !== undefined", timeout=15_000)
        # Waited for in the page (checked every animation frame): polling from here would cost the
        # cores a round trip through the Playwright driver 50 times a second.
        with contextlib.suppress(PlaywrightTimeout):
            page.wait_for_function("(words) => words.some((w) => document.getElementById('notice').textContent.includes(w))",
                                   arg=list(OUTCOMES), timeout=15_000)
        text = page.locator("#notice").inner_text()
        page.wait_for_timeout(100)  # the drawing after the message
        m = page.evaluate(f"window.hairbot.metrics.picks['{click_id}'] || {{}}")
        picks.append({**m, "click_epoch_ms": origin_ms + m.get("t_click", float("nan"))})
        outcomes[text[:90]] = outcomes.get(text[:90], 0) + 1
        for key, values in times.items():
            if key in m:
                values.append(m[key])
        if page.get_by_role("button", name="Try another point").is_enabled():
            page.get_by_role("button", name="Try another point").click()
        page.wait_for_timeout(300)
    return times, outcomes, picks


_PLAN_LINE = re.compile(r"path (\S+): answered in (\d+) ms \(waited for a core (\d+) ms\), plan (\d+) ms \((.*)\); CPU (\d+) ms;")


def _plan_log(log_path: Path) -> dict[str, dict[str, float]]:
    """path_id -> {"answer": ms, "waited for a core": ms, "plan": ms, "plan CPU": ms, stage: ms} from
    the trajectory service's log."""
    found = {}
    for match in _PLAN_LINE.finditer(log_path.read_text(errors="replace") if log_path.exists() else ""):
        stages = {name: float(ms) for name, ms in re.findall(r"(\w+) (\d+) ms/\d+", match.group(5))}
        found[match.group(1)] = {"answer": float(match.group(2)), "waited for a core": float(match.group(3)),
                                 "plan": float(match.group(4)), "plan CPU": float(match.group(6)), **stages}
    return found


def _breakdown(picks: list[dict], stamps: dict[str, dict], planned_ms: dict[str, float], plans: dict[str, dict[str, float]],
               ok: bool) -> list[dict]:
    """Rows of per-stage times (ms) of the clicks whose answer from the arm, a preview (`ok`) or a
    refusal, was drawn on the page. planned_ms: each candidate's compute time, by request id."""
    requests = sorted((stamp, rid) for rid, (stamp, _, _) in stamps["path/request"].items())
    stages: dict[str, list[float]] = {}

    def add(name: str, value: float) -> None:
        stages.setdefault(name, []).append(value)

    kind = "preview" if ok else "refusal"
    for m in picks:
        if "t_verdict" not in m or ("t_preview" in m) != ok:
            continue
        click_ns = m["click_epoch_ms"] * 1e6
        rid = next((r for stamp, r in requests if stamp >= click_ns - 5e6), None)  # the first after the click (5 ms of clock slack)
        if rid is None or rid not in stamps["path/candidate"] or rid not in stamps["arm/trajectory"]:
            continue
        t_request, t_candidate = stamps["path/request"][rid][0], stamps["path/candidate"][rid][0]
        t_answer, path_id, _ = stamps["arm/trajectory"][rid]
        add("page + bridge: click to path/request made", (t_request - click_ns) / 1e6)
        add("planner: path/request to path/candidate made", (t_candidate - t_request) / 1e6)
        if rid in planned_ms:
            add("planner: the answer's own compute (its compute_ms)", planned_ms[rid])
        add(f"trajectory: path/candidate to {kind} made", (t_answer - t_candidate) / 1e6)
        for name, ms in plans.get(path_id, {}).items():
            add(f"trajectory: {name} (service log)" if name in ("answer", "waited for a core", "plan", "plan CPU") else f"trajectory: {name} (plan stage)", ms)
        add(f"bus + bridge + page: {kind} made to drawn", (click_ns + m["t_verdict"] * 1e6 - t_answer) / 1e6)
        if "t_verdict_msg" in m:
            add(f"bus + bridge: {kind} made to the page's message", (click_ns + m["t_verdict_msg"] * 1e6 - t_answer) / 1e6)
            add(f"page: that message to {kind} drawn", m["t_verdict"] - m["t_verdict_msg"])
    return [{"measure": f"{kind}s: {name}", **percentiles_ms(values)} for name, values in stages.items()]


def _bridge_alone_fps(seconds: float) -> tuple[int, float]:
    """The live view's ceiling: only the bridge runs, fed 640x480 frames and masks at 30 Hz."""
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory(prefix="hairbot-bench-ui-") as tmp, \
            SystemUnderTest(Path(tmp) / "logs", Path(tmp) / "ui.json", services="ui_bridge") as sut, \
            open_bus(sut.bus_settings("camera_kinect"), "bench_ui", alive=False) as camera, \
            open_bus(sut.bus_settings("segmenter"), "bench_ui_masks", alive=False) as masks, SyntheticCamera(camera, 30.0, masks), \
            sync_playwright() as p:
        browser = launch_chromium(p)
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        page.goto(sut.url)
        page.wait_for_function("window.hairbot.metrics.frames > 10", timeout=30_000)
        f0, t0 = page.evaluate("window.hairbot.metrics.frames"), time.monotonic()
        time.sleep(seconds)
        f1, t1 = page.evaluate("window.hairbot.metrics.frames"), time.monotonic()
        browser.close()
    return f1 - f0, (f1 - f0) / (t1 - t0)


def bench_command(args: argparse.Namespace) -> dict:
    from playwright.sync_api import sync_playwright

    seconds = float(getattr(args, "seconds", 5.0))
    clicks = int(getattr(args, "clicks", None) or CLICKS)
    if clicks < 3:
        raise SystemExit(f"hairbot bench ui: --clicks must be at least 3, got {clicks}")
    speed_ms = machine_speed_ms()  # before anything of hairbot runs
    with tempfile.TemporaryDirectory(prefix="hairbot-bench-ui-") as tmp, \
            SystemUnderTest(Path(tmp) / "logs", Path(tmp) / "ui.json") as sut, _BusTap(sut.bus_settings()) as tap:
        deadline = time.monotonic() + 60
        while tap.mask is None or tap.frame is None:
            if time.monotonic() > deadline:
                raise RuntimeError("no camera frame and hair mask on the bus within 60 s")
            time.sleep(0.2)
        compose = _compose_cost(tap.frame, tap.mask)
        with sync_playwright() as p:
            browser = launch_chromium(p)
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            page.goto(sut.url)
            page.wait_for_function("window.hairbot.metrics.frames > 5", timeout=30_000)
            f0, c0, t0 = page.evaluate("window.hairbot.metrics.frames"), tap.frames, time.monotonic()
            time.sleep(seconds)
            f1, c1, t1 = page.evaluate("window.hairbot.metrics.frames"), tap.frames, time.monotonic()
            off_points = [off_hair_point(tap.mask.mask)] * 5
            on_points = (hair_points(tap.mask.mask, margin_px=20, rows=clicks // 3) * 2)[:clicks]
            tap.close_streams()
            off, _, _ = _clicks(page, off_points)
            on, outcomes, picks = _clicks(page, on_points)
            browser.close()
        time.sleep(0.5)  # the last log lines
        log = Path(tmp) / "logs" / "trajectory.log"
        plans = _plan_log(log)
        stages = [row for ok in (True, False) for row in _breakdown(picks, tap.stamps, tap.compute_ms, plans, ok)]
        searches = log.read_text(errors="replace").count("ready configuration for frame") if log.exists() else 0
    alone = _bridge_alone_fps(seconds)
    load = os.getloadavg()
    rows = [
        {"measure": "click off the hair to its message drawn", **percentiles_ms(off["t_answer"])},
        {"measure": "click on the hair to path drawn", **percentiles_ms(on["t_path"])},
        {"measure": "click on the hair to the arm's answer drawn", **percentiles_ms(on["t_verdict"])},
        {"measure": "click on the hair to preview drawn", **percentiles_ms(on["t_preview"])},
        {"measure": "browser frames/s", "n": f1 - f0, "value": (f1 - f0) / (t1 - t0)},
        {"measure": "camera frames/s on the bus", "n": c1 - c0, "value": (c1 - c0) / (t1 - t0)},
        {"measure": "browser frames/s, bridge alone, 30 Hz synthetic camera", "n": alone[0], "value": alone[1]},
        {"measure": "compose + jpeg 640x480 (ms)", **percentiles_ms(compose)},
        *stages,
    ]
    notes = [
        f"{clicks} clicks on the hair; what the page said: " + "; ".join(f"{v} x {k!r}" for k, v in outcomes.items()),
        "off the hair: the page and the bridge alone (nothing is sent on the bus); on the hair: also planner and trajectory",
        "the arm's answer: the trajectory service's preview, or its reason for refusing the path, on the page",
        "click times: the page's performance.now() from the click event to the end of the animation frame that drew it",
        ("stages, per click answered with a preview and with a refusal: from the messages' stamp_ns and the page's "
         "clock; 'service log' and 'plan stage' rows are the trajectory service's own (wall) timing of each answer"),
        f"the trajectory service searched for a ready configuration {searches} times, each when a mask arrived (not on a click)",
        "target: click to preview p95 <= 150 ms; browser frames/s >= 15 (the camera's rate is the ceiling)",
        f"load average during the run: {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} on {os.cpu_count()} CPUs",
        f"this machine's speed just before: a 3-million-step Python loop took {speed_ms:.0f} ms (compare runs alike in this)",
    ]
    return {"rows": rows, "notes": notes}


if __name__ == "__main__":
    from benchmarks.cli import format_table

    print(format_table(bench_command(argparse.Namespace(seconds=5.0))))
