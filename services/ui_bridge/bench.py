"""`hairbot bench ui`: the page as a person sees it, with every service running on this machine.

Measured in headless Chromium against `hairbot up` on the simulated default: the live view's frame
rate (beside the camera's own rate on the bus, its ceiling), and the time from a click on the hair
to the planned path, then the trajectory preview, drawn on the page (the page's own clock, from
the click event to the end of the animation frame that drew it; target: preview p95 <= 150 ms).
Also the bridge's per-frame cost: mask overlay and JPEG of a live frame.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import threading
import time
from pathlib import Path
from typing import Self


from common.bench import percentiles_ms
from common.bus import BusSettings, open_bus
from services.ui_bridge.mask_overlay import compose_view_bgr, encode_jpeg
from services.ui_bridge.page_driver import (
    SyntheticCamera,
    SystemUnderTest,
    click_pixel,
    hair_points,
    launch_chromium,
    off_hair_point,
)

CLICKS = 12
OUTCOMES = ("Check the preview", "cannot", "No path", "did not answer", "No motion preview", "not on the hair", "has not been found")


class _BusTap:
    """Counts camera frames and keeps the newest frame and hair mask, from a thread."""

    def __init__(self, endpoint: str):
        self.endpoint, self.frames, self.frame, self.mask = endpoint, 0, None, None
        self._stop = threading.Event()

    def __enter__(self) -> Self:
        self._cm = open_bus(BusSettings(connect=[self.endpoint]), "bench_ui", alive=False)
        inbox = self._cm.__enter__().inbox("camera/rgbd", "hair/mask")

        def run() -> None:
            while not self._stop.is_set():
                got = inbox.get(timeout=0.05)
                if got is None:
                    continue
                if got.topic == "camera/rgbd":
                    self.frames, self.frame = self.frames + 1, got.message
                else:
                    self.mask = got.message
        self._thread = threading.Thread(target=run, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(2)
        self._cm.__exit__(*exc)


def _compose_cost(frame, mask, repeats: int = 60) -> list[float]:
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        encode_jpeg(compose_view_bgr(frame.rgb, mask.mask))
        out.append((time.perf_counter() - t) * 1e3)
    return out


def _clicks(page, points: list[tuple[int, int]]) -> tuple[dict[str, list[float]], dict[str, int]]:
    """Click each point; the page's times to its first answer, the path and the preview, and what it said."""
    times: dict[str, list[float]] = {"t_answer": [], "t_path": [], "t_verdict": [], "t_preview": []}
    outcomes: dict[str, int] = {}
    for x, y in points:
        page.wait_for_function("window.hairbot.metrics.mask === true", timeout=30_000)
        click_id = f"c{page.evaluate('Object.keys(window.hairbot.metrics.picks).length') + 1}"
        click_pixel(page, x, y)
        page.wait_for_function(f"(window.hairbot.metrics.picks['{click_id}'] || {{}}).t_answer !== undefined", timeout=15_000)
        deadline = time.monotonic() + 15
        text = ""
        while time.monotonic() < deadline and not any(w in text for w in OUTCOMES):
            time.sleep(0.02)
            text = page.locator("#notice").inner_text()
        page.wait_for_timeout(100)  # the drawing after the message
        m = page.evaluate(f"window.hairbot.metrics.picks['{click_id}'] || {{}}")
        outcomes[text[:90]] = outcomes.get(text[:90], 0) + 1
        for key, values in times.items():
            if key in m:
                values.append(m[key])
        if page.get_by_role("button", name="Try another point").is_enabled():
            page.get_by_role("button", name="Try another point").click()
        page.wait_for_timeout(300)
    return times, outcomes


def _bridge_alone_fps(seconds: float) -> tuple[int, float]:
    """The live view's ceiling: only the bridge runs, fed 640x480 frames and masks at 30 Hz."""
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory(prefix="hairbot-bench-ui-") as tmp, \
            SystemUnderTest(Path(tmp) / "logs", Path(tmp) / "ui.json", services="ui_bridge") as sut, \
            open_bus(BusSettings(connect=[sut.endpoint]), "bench_ui", alive=False) as bus, SyntheticCamera(bus, 30.0), \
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
    with tempfile.TemporaryDirectory(prefix="hairbot-bench-ui-") as tmp, \
            SystemUnderTest(Path(tmp) / "logs", Path(tmp) / "ui.json") as sut, _BusTap(sut.endpoint) as tap:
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
            off, _ = _clicks(page, [off_hair_point(tap.mask.mask)] * 5)
            on, outcomes = _clicks(page, (hair_points(tap.mask.mask, margin_px=20, rows=CLICKS // 3) * 2)[:CLICKS])
            browser.close()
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
    ]
    notes = [
        f"{CLICKS} clicks on the hair; what the page said: " + "; ".join(f"{v} x {k!r}" for k, v in outcomes.items()),
        "off the hair: the page and the bridge alone (nothing is sent on the bus); on the hair: also planner and trajectory",
        "the arm's answer: the trajectory service's preview, or its reason for refusing the path, on the page",
        "click times: the page's performance.now() from the click event to the end of the animation frame that drew it",
        "target: click to preview p95 <= 150 ms; browser frames/s >= 15 (the camera's rate is the ceiling)",
        f"load average during the run: {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} on {os.cpu_count()} CPUs",
    ]
    return {"rows": rows, "notes": notes}


if __name__ == "__main__":
    from common.bench import format_table

    print(format_table(bench_command(argparse.Namespace(seconds=5.0))))
