"""The page in headless Chromium against the bridge alone (the test plays the camera and segmenter):
frame rate, accessibility, keyboard, switch scanning, services shown down, and a lost connection."""

from __future__ import annotations

import signal
import subprocess
import time

import pytest

from tests.conftest import REPO, free_port, hairbot, wait_port
from tests.services.ui_bridge.browser import chromium, open_page, shot, wait_notice  # noqa: F401 (fixture)
from tests.services.ui_bridge.fake_world import HAIR, OFF_HAIR, ON_HAIR, FakeWorld, H, W


@pytest.fixture(scope="module")
def bridge(router_env, tmp_path_factory):
    port = free_port()
    proc = subprocess.Popen(hairbot("run", "ui_bridge", "--set", f"ui_bridge.port={port}",
                                    "--set", f"ui_bridge.settings_file={tmp_path_factory.mktemp('ui') / 'ui.json'}"),
                            cwd=REPO, env=router_env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wait_port(port, 30)
    yield proc, f"http://127.0.0.1:{port}/"
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        proc.wait(10)


@pytest.fixture
def world(bus_settings):
    with FakeWorld(bus_settings, rate_hz=30.0) as w:
        yield w


@pytest.fixture
def page(chromium, bridge, world):  # noqa: F811
    errors: list[str] = []
    p = open_page(chromium, bridge[1], errors)
    p.wait_for_function("document.getElementById('services').textContent.includes('planner')")
    yield p
    p.close()
    assert errors == [], errors


def contrast(fg: str, bg: str) -> float:
    """WCAG 2 contrast ratio of two CSS rgb()/rgba() colours."""
    def lum(css):
        parts = [float(v) for v in css[css.index("(") + 1:-1].split(",")[:3]]
        lin = [c / 255 / 12.92 if c / 255 <= 0.04045 else ((c / 255 + 0.055) / 1.055) ** 2.4 for c in parts]
        return 0.2126 * lin[0] + 0.7152 * lin[1] + 0.0722 * lin[2]
    a, b = sorted((lum(fg), lum(bg)), reverse=True)
    return (a + 0.05) / (b + 0.05)


def test_the_live_view_runs_at_15_frames_per_second_or_more(page, world):
    page.wait_for_timeout(3000)
    fps = page.evaluate("window.hairbot.metrics.fps")
    assert fps >= 15, f"{fps} frames/s in the browser with the camera at 30 frames/s"


def test_the_camera_view_shows_the_whole_frame_at_its_aspect_ratio(page):
    view = page.get_by_label("camera view")
    box = view.bounding_box()
    assert abs(box["width"] / box["height"] - W / H) < 0.01
    assert page.evaluate("[document.getElementById('view').width, document.getElementById('view').height]") == [W, H]
    assert box["y"] + box["height"] <= 900 and box["x"] + box["width"] <= 1280  # all of it on screen


def test_names_targets_and_contrast(page):
    for name in ("Accept", "Try another point", "STOP"):
        assert page.get_by_role("button", name=name, exact=True).count() == 1
    stop = page.get_by_role("button", name="STOP").bounding_box()
    assert stop["width"] >= 200 and stop["height"] >= 96
    for name in ("Accept", "Try another point"):
        b = page.get_by_role("button", name=name).bounding_box()
        assert b["width"] >= 44 and b["height"] >= 64  # WCAG 2.5.5 asks 44 x 44 CSS px
    styles = page.evaluate("""() => {
        const look = (el) => { const s = getComputedStyle(el); let bg = s.backgroundColor, p = el;
            while (bg === 'rgba(0, 0, 0, 0)' && p.parentElement) { p = p.parentElement; bg = getComputedStyle(p).backgroundColor; }
            return [s.color, bg]; };
        const out = ['stop', 'connection', 'view-help', 'settings-title', 'another', 'accept', 'services'].map(id =>
            [id, ...look(document.getElementById(id))]);
        const notice = document.getElementById('notice'), saved = notice.className;
        for (const level of ['info', 'busy', 'error', 'done', 'stop']) {   // every look a message can take
            notice.className = `notice level-${level}`; out.push([`notice ${level}`, ...look(notice)]); }
        notice.className = saved;
        const accept = document.getElementById('accept'); accept.disabled = false;
        out.push(['accept enabled', ...look(accept)]); accept.disabled = true;
        return out; }""")
    for element, fg, bg in styles:
        assert contrast(fg, bg) >= 4.5, f"{element}: {fg} on {bg} is {contrast(fg, bg):.2f}:1 (WCAG AA needs 4.5)"


def test_focus_order_and_a_visible_focus_ring(page):
    order = []
    for _ in range(7):
        page.keyboard.press("Tab")
        order.append(page.evaluate("document.activeElement.getAttribute('aria-label') || document.activeElement.textContent.trim() || document.activeElement.id"))
        outline = page.evaluate("getComputedStyle(document.activeElement).outlineStyle")
        assert outline != "none", f"no focus ring on {order[-1]}"
    assert order[:4] == ["STOP", "camera view", "comb-each", "Comb my hair"]  # Pause and End session: disabled, no session
    assert "force_limit_n" in order  # Accept and Try another point are disabled with no preview: skipped


def test_keyboard_picks_and_escape_stops(page, world):
    page.get_by_label("camera view").focus()
    since = time.monotonic()
    page.keyboard.press("Enter")  # the cursor starts on the hair
    req = world.wait_for("path/request", since=since)
    y0, x0 = HAIR[0].start, HAIR[1].start
    assert x0 <= req.x < HAIR[1].stop and y0 <= req.y < HAIR[0].stop
    for key in ("ArrowLeft", "ArrowLeft", "ArrowUp"):
        page.keyboard.press(key)
    page.keyboard.press("Enter")
    second = world.wait_for("path/request", lambda m: m.request_id != req.request_id, since=since)
    assert (second.x, second.y) == (req.x - 16, req.y - 8)  # 8 px per arrow press
    since = time.monotonic()
    page.keyboard.press("Escape")
    stop = world.wait_for("arm/stop", since=since)
    assert stop.reason == "STOP pressed on the web page"
    shot(page, "ui_keyboard")


def test_a_click_off_the_hair_says_so_and_sends_nothing(page, world):
    since = time.monotonic()
    box = page.get_by_label("camera view").bounding_box()
    page.mouse.click(box["x"] + OFF_HAIR[0] * box["width"] / W, box["y"] + OFF_HAIR[1] * box["height"] / H)
    wait_notice(page, "not on the hair")
    page.wait_for_timeout(300)
    assert world.of("path/request", since=since) == []


def test_single_switch_scanning_picks_a_point_on_the_hair(page, world):
    page.get_by_label("Scan step").fill("0.5")
    page.get_by_label("Scan step").dispatch_event("change")
    page.get_by_label("Switch scanning (one switch: Space or Enter selects)").check()
    page.wait_for_function("document.getElementById('view').classList.contains('scan-highlight')", timeout=10_000)
    page.keyboard.press(" ")
    page.wait_for_function(f"(s => s.mode === 'rows' && s.view.scanLine.value > {HAIR[0].start + 10})(window.hairbot.scanner)", timeout=15_000)
    page.keyboard.press(" ")
    page.wait_for_function(f"(s => s.mode === 'cols' && s.view.scanLine.value > {HAIR[1].start + 10})(window.hairbot.scanner)", timeout=15_000)
    since = time.monotonic()
    page.keyboard.press(" ")
    req = world.wait_for("path/request", since=since - 0.2)
    assert HAIR[1].start <= req.x < HAIR[1].stop and HAIR[0].start <= req.y < HAIR[0].stop
    page.get_by_label("Switch scanning (one switch: Space or Enter selects)").uncheck()


def test_a_service_down_is_named_and_what_needs_it_is_off(page, world):
    world.down("segmenter")
    page.wait_for_function("document.getElementById('blocked').textContent.includes('segmenter')", timeout=5000)
    assert "hair finding (segmenter): not running" in page.locator("#services").inner_text()
    assert page.get_by_label("camera view").get_attribute("aria-disabled") == "true"
    since = time.monotonic()
    box = page.get_by_label("camera view").bounding_box()
    page.mouse.click(box["x"] + ON_HAIR[0] * box["width"] / W, box["y"] + ON_HAIR[1] * box["height"] / H)
    wait_notice(page, "segmenter")
    assert world.of("path/request", since=since) == []
    shot(page, "ui_service_down")
    world.up("segmenter")


def test_a_lost_connection_is_shown_at_once(page, bridge):
    proc, _ = bridge
    assert page.locator("#lost").is_hidden()
    proc.kill()  # the bridge dies without a goodbye
    t = time.monotonic()
    page.locator("#lost").wait_for(state="visible", timeout=2000)
    assert time.monotonic() - t < 1.0
    assert "Connection lost" in page.locator("#connection").inner_text()
    assert page.get_by_role("button", name="STOP").is_enabled()
    shot(page, "ui_connection_lost")
