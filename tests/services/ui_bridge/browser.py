"""Shared pieces of the browser tests: the Chromium fixture, screenshots, waiting on the page."""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import pytest

from tests.conftest import REPO

ARTIFACTS = REPO / "artifacts" / "ui"

if shutil.which("chromium") is None:
    pytest.skip("Debian's chromium is not installed (`apt-get install chromium`; .ci/run does it)", allow_module_level=True)
playwright_api = pytest.importorskip("playwright.sync_api", reason="the playwright Python package is not installed")


@pytest.fixture(scope="module")
def chromium():
    from benchmarks.page_driver import launch_chromium

    with playwright_api.sync_playwright() as p:
        browser = launch_chromium(p)
        yield browser
        browser.close()


def open_page(chromium, url: str, errors: list):
    page = chromium.new_page(viewport={"width": 1280, "height": 900})
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(url)
    page.wait_for_function("window.hairbot && window.hairbot.metrics.frames > 2", timeout=30_000)
    return page


def shot(page, name: str) -> Path:
    """A screenshot of this step, kept as a test artefact under artifacts/ui/."""
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    path = ARTIFACTS / f"{name}.png"
    page.screenshot(path=str(path), full_page=False)
    return path


def notice(page) -> str:
    return page.locator("#notice").inner_text()


def wait_notice(page, *words: str, timeout: float = 10.0) -> str:
    deadline = time.monotonic() + timeout
    text = ""
    while time.monotonic() < deadline:
        text = notice(page)
        if any(w in text for w in words):
            return text
        time.sleep(0.05)
    raise AssertionError(f"the page never said any of {words}; it says: {text!r}")


NO_MASK = "has not been found"


def click_on_view(page, x: float, y: float, *words: str, attempts: int = 10, timeout: float = 20.0) -> str:
    """Click image pixel (x, y) until the page answers with one of `words` (a frame shown while the
    segmenter lagged has no mask to pick on: wait for one that has, and click again)."""
    from benchmarks.page_driver import click_pixel

    text = ""
    for _ in range(attempts):
        # A system just started on a loaded machine (a CI run beside a benchmark) showed its first
        # mask after more than 30 s: this is about the click's answer, not that latency.
        page.wait_for_function("window.hairbot.metrics.mask === true", timeout=90_000)
        before = page.evaluate("window.hairbot.metrics.frames")
        mine = f"c{page.evaluate('Object.keys(window.hairbot.metrics.picks).length') + 1}"
        click_pixel(page, x, y)
        # The notice on show may still answer the click before (a CI run read an earlier click's
        # "Check the preview" and went on while this click replaced it): wait for this one's.
        page.wait_for_function(f"window.hairbot.metrics.answers === '{mine}'", timeout=timeout * 1000)
        text = wait_notice(page, NO_MASK, *words, timeout=timeout)
        if NO_MASK not in text:
            return text
        page.wait_for_function(f"window.hairbot.metrics.frames > {before + 3}")
    raise AssertionError(f"no frame with a hair mask to click on after {attempts} tries: {text!r}")
