"""The whole system as a person uses it: `hairbot up` on the simulated default, the page in headless
Chromium. Pick a point on the hair, see the path and the preview, accept, see progress and the end,
and check on the bus that the arm moved; STOP mid-stroke and check the arm halted.

Skipped, with the reason, while the segmenter has no weights or a service is still a placeholder."""

from __future__ import annotations

import os
import re
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from common.bus import BusSettings, open_bus
from tests.conftest import REPO
from tests.services.ui_bridge.browser import (  # noqa: F401 (fixture)
    chromium,
    click_on_view,
    open_page,
    shot,
    wait_notice,
)


def _missing() -> str:
    weights = Path(os.environ.get("HAIRBOT__SEGMENTER__WEIGHTS") or REPO / "services/segmenter/weights/hair_segmenter.pt")
    if not weights.is_file():
        return f"no segmenter weights at {weights}: the page cannot find the hair until they land"
    for name in ("trajectory", "arm_jaco"):
        if "consume(ctx)" in (REPO / f"services/{name}/main.py").read_text():
            return f"services/{name} is still a placeholder (its main.py calls consume(ctx))"
    return ""


pytestmark = pytest.mark.skipif(bool(_missing()), reason=_missing() or "-")


class BusWatch:
    """The test's own view of the bus: the newest hair mask, and every arm state, arm event and request."""

    def __init__(self, settings: BusSettings):
        self.settings, self.mask, self.log = settings, None, []
        self._stop = threading.Event()

    def __enter__(self):
        self._cm = open_bus(self.settings, "browser_test", alive=False)
        bus = self._cm.__enter__()
        self._inbox = bus.inbox("hair/mask", "arm/state", "arm/event", "path/request", "arm/stop", "arm/decision",
                                "arm/trajectory", "session/request")
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(2)
        self._cm.__exit__(*exc)

    def _run(self):
        while not self._stop.is_set():
            got = self._inbox.get(timeout=0.05)
            if got is None:
                continue
            if got.topic == "hair/mask":
                self.mask = got.message.mask
            else:
                self.log.append((time.monotonic(), got.topic, got.message))

    def of(self, topic, since=0.0):
        return [m for t, n, m in list(self.log) if n == topic and t >= since]

    def states(self, since=0.0):
        return [(t, m) for t, n, m in list(self.log) if n == "arm/state" and t >= since]


@pytest.fixture(scope="module")
def system(tmp_path_factory):
    from benchmarks.page_driver import SystemUnderTest

    tmp = tmp_path_factory.mktemp("system")
    # A still person (sim.motion=0): with the default sway of a few mm, strokes planned on one frame
    # often end on the 5 N force stop (issue 6; up to 3 in a row on a loaded CI machine). These
    # tests are about the page's flow; the force stop is tested in tests/services/arm_jaco.
    with SystemUnderTest(tmp / "logs", tmp / "ui.json", extra_sets=("sim.motion=0",)) as sut, BusWatch(sut.bus_settings()) as watch:
        deadline = time.monotonic() + 30
        while watch.mask is None or not watch.mask.any():
            assert time.monotonic() < deadline, "no hair mask on the bus within 30 s"
            time.sleep(0.2)
        yield sut, watch


@pytest.fixture
def page(chromium, system):  # noqa: F811
    sut, _ = system
    errors: list[str] = []
    p = open_page(chromium, sut.url, errors)
    p.wait_for_function("document.getElementById('services').textContent.includes('arm_jaco')")
    yield p
    p.close()
    assert errors == [], errors


def _fast_strokes(page):
    """The user's comb speed at its maximum, with the page's own slider (End key), so strokes are short;
    and their force limit at 10 N: on the default scene about one stroke in three ends on the 5 N
    force stop at 5.0-5.5 N (issue 6, `hairbot stroke --accept` on `hairbot up`), and these tests are
    about the page's flow. The force stop itself is tested in tests/services/arm_jaco and `hairbot bench arm`."""
    slider = page.get_by_label("Comb speed")
    slider.focus()
    page.keyboard.press("End")
    page.wait_for_function("document.getElementById('comb_speed_m_s-out').textContent.startsWith('0.15')")
    force = page.get_by_label("Force limit")
    force.focus()
    page.keyboard.press("End")  # 15 N, the cap; then down in 0.5 N steps
    for _ in range(10):
        page.keyboard.press("ArrowLeft")
    page.wait_for_function("document.getElementById('force_limit_n-out').textContent.startsWith('10')")


def _preview(page, watch, name, first: int = 0) -> int:
    """Click points on the hair (top first, from the `first`-th) until the arm's preview is shown;
    screenshots of path and preview. Returns the index of the point that gave it."""
    from playwright.sync_api import expect

    from benchmarks.page_driver import hair_points

    tried = []
    for i, (x, y) in list(enumerate(hair_points(watch.mask, margin_px=20)))[first:]:  # the person sways: well inside the hair
        text = click_on_view(page, x, y, "Check the preview", "cannot", "No path", "did not answer", "No motion preview",
                             "not on the hair")
        tried.append(((x, y), text))
        if text.startswith("Check the preview"):
            # Enabled once the arm is idle (after a force stop the comb first gives way).
            expect(page.get_by_role("button", name="Accept")).to_be_enabled(timeout=20_000)
            shot(page, f"{name}_preview")
            return i
    pytest.fail(f"no start point gave a preview: {tried}")


def _accept(page, timeout_s: float = 30.0) -> None:
    """Press Accept; if it stays disabled, fail with what the page says instead (a CI run once saw
    it go disabled right after the preview, under heavy load, without saying why)."""
    button = page.get_by_role("button", name="Accept")
    deadline = time.monotonic() + timeout_s
    while button.is_disabled():
        if time.monotonic() > deadline:
            shot(page, "accept_disabled")
            pytest.fail(f"Accept stayed disabled {timeout_s:.0f} s; notice: {page.locator('#notice').inner_text()!r}; "
                        f"blocked: {page.locator('#blocked').inner_text()!r}; arm: {page.locator('#arm-status').inner_text()!r}")
        time.sleep(0.1)
    button.click()


def _moved(watch, since):
    qs = np.array([m.q for _, m in watch.states(since)])
    return float(np.abs(qs - qs[0]).max()) if len(qs) else 0.0


def test_click_off_the_hair_says_so_and_sends_nothing(page, system):
    from benchmarks.page_driver import off_hair_point

    _, watch = system
    x, y = off_hair_point(watch.mask)
    since = time.monotonic()
    assert "not on the hair" in click_on_view(page, x, y, "not on the hair")
    page.wait_for_timeout(400)
    assert watch.of("path/request", since) == []
    shot(page, "ui_off_hair")


def test_pick_preview_accept_and_the_stroke_runs_to_its_end(page, system):
    _, watch = system
    _fast_strokes(page)
    first, force_stops = 0, []
    while True:
        first = _preview(page, watch, "ui_stroke", first) + 1
        assert page.locator("#p-duration").inner_text().endswith(" s")
        since = time.monotonic()
        _accept(page)
        wait_notice(page, "Combing", timeout=10)
        page.wait_for_function("document.getElementById('progress').value > 0.05", timeout=30_000)
        shot(page, "ui_stroke_running")
        text = wait_notice(page, "Stroke done", "stopped", "refused", "fault", "lost", "did not start", timeout=90)
        shot(page, "ui_stroke_done")
        if text.startswith("Stroke done"):
            break
        # Known: strokes may end on the 5 N force stop (issue 6: the planned depth meets the skin
        # where the hair is thin) or, on a loaded machine, on the 0.5 s heartbeat watchdog (issue 7:
        # the page's heartbeat comes late). Those stops are the safety working; anything else ending
        # the stroke fails here, and so do three such stops.
        assert text.startswith(("The stroke stopped: force", "The stroke stopped: no heartbeat")), text
        force_stops.append(text)
        assert len(force_stops) < 3, force_stops
    events = [e.event for e in watch.of("arm/event", since)]
    assert events[:1] == ["started"] and "done" in events
    assert _moved(watch, since) > 0.05, "the arm's joints did not move"


def test_stop_mid_stroke_halts_the_arm(page, system):
    _, watch = system
    _fast_strokes(page)
    _preview(page, watch, "ui_stop")
    since = time.monotonic()
    _accept(page)
    deadline = time.monotonic() + 30
    while _moved(watch, since) < 0.02:  # moving for real
        assert time.monotonic() < deadline, "the arm did not start moving"
        time.sleep(0.05)
    page.get_by_role("button", name="STOP").click()
    stopped_at = time.monotonic()
    wait_notice(page, "STOP sent", "The stroke stopped", timeout=2)
    deadline = time.monotonic() + 3
    while not (stops := watch.of("arm/stop", since)) and time.monotonic() < deadline:
        time.sleep(0.05)  # the page says "STOP sent" as it sends; the bus tap may see it a moment later
    assert stops and stops[0].reason == "STOP pressed on the web page"
    deadline = time.monotonic() + 5
    while not any(e.event == "stopped" for e in watch.of("arm/event", since)):
        assert time.monotonic() < deadline, "the arm never reported the stop"
        time.sleep(0.05)
    time.sleep(1.0)
    still = [m for t, m in watch.states(stopped_at + 0.7)]
    assert still and all(m.status != "moving" for m in still)
    qs = np.array([m.q for m in still])
    assert float(np.abs(qs - qs[0]).max()) < 1e-3, "the arm kept moving after STOP"
    text = wait_notice(page, "The stroke stopped", timeout=3)
    assert "STOP pressed on the web page" in text  # the arm's own words for why
    shot(page, "ui_stopped")


def test_without_a_head_reference_the_page_says_the_head_is_not_tracked(page, system):
    from playwright.sync_api import expect

    expect(page.locator("#arm-head")).to_have_text("not tracked (no head reference)", timeout=10_000)


def test_the_page_draws_where_a_stroke_can_start(page, system):
    """The planner's probes, the trajectory service's plans of them, path/region, the page."""
    import re

    from playwright.sync_api import expect

    expect(page.locator("#region-note")).to_have_text(re.compile(r"^(Green squares|No spot)"), timeout=120_000)
    cells = page.evaluate("window.hairbot.metrics.regionCells")
    assert isinstance(cells, int) and cells >= 0, "the page holds the region it draws"
    shot(page, "ui_region")


def test_comb_my_hair_pauses_runs_exactly_the_previews_shown_and_esc_ends_it(page, system):
    """The session-wide accept: the stroke shown runs after the pause unless Pause is pressed; every
    accept names the preview the trajectory service published; Esc stops the arm and the session."""
    from playwright.sync_api import expect

    _, watch = system
    _fast_strokes(page)
    since = time.monotonic()
    page.get_by_label("Accept each stroke of this session").check()
    page.get_by_role("button", name="Comb my hair").click()
    wait_notice(page, "runs by itself", timeout=120)  # the planner's picks the arm cannot comb come first
    page.get_by_role("button", name="Pause").click()
    wait_notice(page, "Paused", timeout=2)
    shot(page, "ui_combing_paused")
    page.wait_for_timeout(5000)  # past the 3 s pause
    assert not [e for e in watch.of("arm/event", since) if e.event == "started"], "a paused session's stroke ran"
    assert watch.of("arm/decision", since) == []
    each = page.get_by_label("Accept each stroke of this session")
    expect(each).to_be_disabled()
    expect(each).to_be_checked()  # as the bridge holds it, for this session only
    page.get_by_role("button", name="Resume").click()
    deadline = time.monotonic() + 20
    while not [e for e in watch.of("arm/event", since) if e.event == "started"]:
        assert time.monotonic() < deadline, f"the resumed session's stroke did not start; the page says {page.locator('#notice').inner_text()!r}"
        time.sleep(0.1)
    text = wait_notice(page, "choosing the next one", "stopped", timeout=90)
    shot(page, "ui_combing_stroke_done")
    if "choosing the next one" in text:
        expect(page.locator("#comb-progress")).to_contain_text(re.compile(r"[1-9]\d* strokes? done"), timeout=10_000)  # or more by now
    page.keyboard.press("Escape")
    wait_notice(page, "STOP sent", "stopped", timeout=3)
    expect(page.get_by_role("button", name="Comb my hair")).to_be_enabled(timeout=10_000)
    expect(page.get_by_label("Accept each stroke of this session")).not_to_be_checked()
    time.sleep(1.0)
    previews = {m.trajectory_id: m for m in watch.of("arm/trajectory", since)}
    decisions = [d for d in watch.of("arm/decision", since) if d.accept]
    assert decisions, "no stroke was accepted"
    for d in decisions:
        assert d.content_hash == previews[d.trajectory_id].content_hash
    started = [e.trajectory_id for e in watch.of("arm/event", since) if e.event == "started"]
    assert set(started) <= {d.trajectory_id for d in decisions}
    ends = [r for r in watch.of("session/request", since) if r.action == "end"]
    assert ends, "the planner was not told the session ended"
