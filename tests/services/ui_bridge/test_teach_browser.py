"""The Teach mode in a real browser: the sim camera, the segmenter and the bridge as processes
(`hairbot up --services ...`), the page in headless Chromium. A simulated caregiver who knows the
true hair (benchmarks/caregiver.py) corrects a captured frame with the mouse after the suggestion;
its strokes are counted. Undo, the keyboard brush, training with its progress and before/after
picture, keep, restore and cancel, all through the page's own controls."""

from __future__ import annotations

import base64
import time

import cv2
import numpy as np
import pytest

from benchmarks.caregiver import iou, next_stroke
from sim_world.settings import SimSettings, build_world
from tests.services.ui_bridge.browser import chromium, open_page, shot  # noqa: F401 (fixture)

VIEW = "left"
MAX_STROKES = 10  # issue 24: a typical frame takes at most this many
DONE_IOU = 0.95


@pytest.fixture(scope="module")
def system(tmp_path_factory):
    from benchmarks.page_driver import SystemUnderTest

    tmp = tmp_path_factory.mktemp("teach")
    sets = ("sim.motion=0", f"sim.view={VIEW}", f"segmenter.profiles_dir={tmp / 'profiles'}", "segmenter.teach_minutes=0.05")
    with SystemUnderTest(tmp / "logs", tmp / "ui.json", extra_sets=sets, services="camera_kinect,segmenter,ui_bridge") as sut:
        yield sut, tmp / "profiles"


@pytest.fixture(scope="module")
def truth():
    world = build_world(SimSettings(view=VIEW, motion=0.0))
    return world.render(VIEW, 0.0).hair_mask.astype(bool)


@pytest.fixture
def page(chromium, system):  # noqa: F811
    sut, _ = system
    errors: list[str] = []
    p = open_page(chromium, sut.url, errors)
    yield p
    p.close()
    assert errors == [], errors


def page_mask(page) -> np.ndarray:
    url = page.evaluate("window.hairbot.teach.editor.maskPng()")
    return cv2.imdecode(np.frombuffer(base64.b64decode(url.split(",", 1)[1]), np.uint8), cv2.IMREAD_GRAYSCALE) > 127


def wait_message(page, *words, timeout=60.0) -> str:
    deadline = time.monotonic() + timeout
    text = ""
    while time.monotonic() < deadline:
        text = page.locator("#teach-message").inner_text()
        if any(w in text for w in words):
            return text
        time.sleep(0.1)
    raise AssertionError(f"the Teach panel never said any of {words}; it says {text!r}")


def open_teach(page, person: str) -> None:
    profile = page.get_by_label("Person")
    profile.fill(person)
    profile.press("Enter")
    profile.blur()  # "change" fires
    page.get_by_role("button", name="Teach the hair mask").click()
    page.wait_for_function(f"window.hairbot.teach.state && window.hairbot.teach.state.profile === '{person}'", timeout=20_000)


def capture(page) -> str:
    before = page.evaluate("window.hairbot.teach.editor.version")
    page.get_by_role("button", name="Capture this frame").click()
    try:
        page.wait_for_function(f"window.hairbot.teach.editor.version > {before}", timeout=20_000)
    except Exception:
        raise AssertionError(f"no captured frame; the panel says {page.locator('#teach-message').inner_text()!r}") from None
    page.locator("#teach-canvas").scroll_into_view_if_needed()
    page.evaluate("document.getElementById('teach-canvas').scrollIntoView({block: 'center'})")
    return page.evaluate("window.hairbot.teach.editor.frameId")


def draw(page, stroke) -> None:
    """The stroke with the page's own controls: the brush chosen, its size set, dragged with the mouse."""
    page.get_by_label("Add hair" if stroke.add else "Remove hair").check()
    page.evaluate("(r) => { const s = document.getElementById('teach-size'); s.value = r; s.dispatchEvent(new Event('input')); }",
                  round(stroke.radius))
    page.evaluate("document.getElementById('teach-canvas').scrollIntoView({block: 'center'})")
    box = page.locator("#teach-canvas").bounding_box()
    w, h = page.evaluate("[window.hairbot.teach.editor.w, window.hairbot.teach.editor.h]")
    at = [(box["x"] + x * box["width"] / w, box["y"] + y * box["height"] / h) for x, y in stroke.points]
    page.mouse.move(*at[0])
    page.mouse.down()
    for point in at[1:]:
        page.mouse.move(*point, steps=3)
    page.mouse.up()


@pytest.mark.timeout(300)
def test_a_caregiver_corrects_a_frame_in_few_strokes_after_the_suggestion(page, system, truth):
    _, profiles = system
    open_teach(page, "ada")
    frame_id = capture(page)
    network = page_mask(page)
    assert network.shape == truth.shape
    version = page.evaluate("window.hairbot.teach.editor.version")
    page.get_by_role("button", name="Snap to edges").click()
    page.wait_for_function(f"window.hairbot.teach.editor.version > {version}", timeout=20_000)
    suggested = page_mask(page)
    mask = suggested
    for drawn in range(2 * MAX_STROKES):
        stroke = next_stroke(mask, truth)
        if iou(mask, truth) >= DONE_IOU or stroke is None:
            break
        draw(page, stroke)
        assert page.evaluate("window.hairbot.teach.editor.strokes") == drawn + 1, "the page took the drag as one stroke"
        mask = page_mask(page)
    strokes = page.evaluate("window.hairbot.teach.editor.strokes")
    shot(page, "teach-corrected")
    print(f"network IoU {iou(network, truth):.3f}, suggested {iou(suggested, truth):.3f}, "
          f"after {strokes} strokes {iou(mask, truth):.3f}")
    assert strokes <= MAX_STROKES, f"{strokes} strokes"
    assert iou(mask, truth) >= min(DONE_IOU, iou(network, truth) + 0.01) or next_stroke(mask, truth) is None

    page.get_by_role("button", name="Save correction").click()
    wait_message(page, "Saved the correction")
    saved = cv2.imread(str(profiles / "ada" / "frames" / frame_id / "mask.png"), cv2.IMREAD_GRAYSCALE) > 127
    assert (saved == mask).all(), "the segmenter keeps exactly the mask the page showed"


@pytest.mark.timeout(300)
def test_a_finger_paints(chromium, system):  # noqa: F811
    sut, _ = system
    context = chromium.new_context(has_touch=True, viewport={"width": 1024, "height": 768})
    page = context.new_page()
    try:
        page.goto(sut.url)
        page.wait_for_function("window.hairbot && window.hairbot.metrics.frames > 2", timeout=30_000)
        open_teach(page, "dee")
        capture(page)
        start = page_mask(page)
        page.get_by_label("Add hair").check()
        page.evaluate("document.getElementById('teach-canvas').scrollIntoView({block: 'center'})")
        box = page.locator("#teach-canvas").bounding_box()
        page.touchscreen.tap(box["x"] + 0.08 * box["width"], box["y"] + 0.6 * box["height"])  # a dab left of the head
        page.wait_for_function("window.hairbot.teach.editor.strokes === 1", timeout=5_000)
        w, h = page.evaluate("[window.hairbot.teach.editor.w, window.hairbot.teach.editor.h]")
        x, y = round(0.08 * w), round(0.6 * h)
        assert page_mask(page)[y - 3:y + 4, x - 3:x + 4].all() and not start[y - 3:y + 4, x - 3:x + 4].any()
    finally:
        context.close()


@pytest.mark.timeout(300)
def test_undo_and_the_keyboard_brush(page):
    open_teach(page, "bea")
    capture(page)
    start = page_mask(page)
    canvas = page.locator("#teach-canvas")
    canvas.focus()
    page.keyboard.press("r")  # the remove brush, then a stroke through the middle of the frame
    page.keyboard.press("Space")
    for _ in range(6):
        page.keyboard.press("Shift+ArrowRight")
    page.keyboard.press("Space")
    assert page.evaluate("window.hairbot.teach.editor.strokes") == 1
    removed = page_mask(page)
    w, h = page.evaluate("[window.hairbot.teach.editor.w, window.hairbot.teach.editor.h]")
    row, right = h // 2, w // 2 + 6 * 24  # the brush started in the middle, went 6 big steps right
    assert not removed[row, w // 2:right].any() and (removed <= start).all()
    page.keyboard.press("a")
    page.keyboard.press("Space")
    page.keyboard.press("Shift+ArrowDown")
    page.keyboard.press("Space")
    added = page_mask(page)
    assert added[row + 4:row + 24, right].all() and (added >= removed).all()
    assert page.evaluate("window.hairbot.teach.editor.strokes") == 2
    page.keyboard.press("Control+z")
    assert (page_mask(page) == removed).all()
    page.get_by_role("button", name="Undo").click()
    assert (page_mask(page) == start).all()
    assert page.get_by_role("button", name="Undo").is_disabled()


@pytest.mark.timeout(400)
def test_train_keep_restore_and_cancel_from_the_page(page, system):
    _, profiles = system
    open_teach(page, "cy")
    ids = []
    for _ in range(2):
        ids.append(capture(page))
        page.get_by_role("button", name="Save correction").click()
        wait_message(page, "Saved the correction")
    version = page.evaluate("window.hairbot.teach.editor.version")
    page.get_by_role("button", name="Frame 1 (corrected)").click()  # an earlier frame, opened again
    page.wait_for_function(f"window.hairbot.teach.editor.version > {version}", timeout=20_000)
    assert page.evaluate("window.hairbot.teach.editor.frameId") == ids[0]
    page.get_by_role("button", name="Train", exact=True).click()
    page.wait_for_function("window.hairbot.teach.state.status === 'training'", timeout=30_000)
    assert page.locator("#teach-progress").is_visible() and page.get_by_role("button", name="Cancel training").is_enabled()
    page.wait_for_function("document.getElementById('teach-comb').textContent.includes('ombing')", timeout=10_000)
    page.wait_for_function("window.hairbot.teach.state.status === 'trained'", timeout=240_000)
    page.wait_for_function("!document.getElementById('teach-compare').hidden", timeout=30_000)
    assert "IoU" in page.locator("#teach-iou").inner_text()
    shot(page, "teach-trained")
    page.get_by_role("button", name="Keep the new weights").click()
    page.wait_for_function("window.hairbot.teach.state.weights === 'taught'", timeout=30_000)
    assert page.locator("#teach-weights").inner_text() == "taught for cy"
    assert (profiles / "cy" / "weights.pt").is_file()
    page.get_by_role("button", name="Restore the previous weights").click()
    page.wait_for_function("window.hairbot.teach.state.weights === 'shipped'", timeout=30_000)
    assert page.locator("#teach-weights").inner_text() == "the shipped ones"

    page.get_by_role("button", name="Train", exact=True).click()
    page.wait_for_function("window.hairbot.teach.state.status === 'training'", timeout=30_000)
    page.get_by_role("button", name="Cancel training").click()
    wait_message(page, "Cancelled")
    assert not (profiles / "cy" / "candidate.pt").exists()
    assert page.locator("#teach-weights").inner_text() == "the shipped ones"
