"""Drive the web page in headless Chromium against a running system (the browser tests and the benchmark).

Debian's chromium with Playwright's Python package, never Playwright's own browser download.
`SystemUnderTest` starts `hairbot up` on its own router port and page port; `SyntheticCamera` feeds
the bridge 640x480 frames and masks when the camera and segmenter are not running; `hair_points`
picks start points well inside the hair from a mask seen on the bus, independently of what the
page draws; `click_pixel` clicks an image pixel of the camera view.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Self

import cv2
import numpy as np

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run"]
REPO = Path(__file__).resolve().parents[1]


class SyntheticCamera:
    """Publishes `camera/rgbd` and a matching `hair/mask` at `rate_hz` from a thread: a 640x480 frame of
    fine texture (it costs the JPEG encoder and the browser's decoder what a real frame does) with a
    square of hair in the middle (`HAIR`: rows, columns)."""

    W, H = 640, 480
    HAIR = (slice(120, 360), slice(200, 440))

    def __init__(self, camera_bus, rate_hz: float = 30.0, mask_bus=None):
        from common.messages import HairMask, RgbdFrame

        # one bus as each role under access control (camera_kinect's frames, segmenter's masks)
        self._camera_bus, self._mask_bus = camera_bus, mask_bus or camera_bus
        self._period, self._stop = 1.0 / rate_hz, threading.Event()
        self._frame_cls, self._mask_cls = RgbdFrame, HairMask
        self.rgb = cv2.GaussianBlur(np.random.default_rng(1).integers(40, 220, (self.H, self.W, 3), dtype=np.uint8), (3, 3), 0)
        self.mask = np.zeros((self.H, self.W), np.uint8)
        self.mask[self.HAIR] = 1
        self.K = np.array([[525.0, 0, self.W / 2], [0, 525.0, self.H / 2], [0, 0, 1]])
        self._thread = threading.Thread(target=self._run, daemon=True, name="synthetic-camera")

    def __enter__(self) -> Self:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(2)

    def _run(self) -> None:
        cam, seg = self._camera_bus.publisher("camera/rgbd"), self._mask_bus.publisher("hair/mask")
        depth = np.zeros((self.H, self.W), np.uint16)
        due = time.monotonic()
        while not self._stop.wait(max(0.0, due - time.monotonic())):
            due += self._period
            frame = self._frame_cls(source="test", K=self.K, T_base_cam=np.eye(4), depth_scale=0.001, rgb=self.rgb, depth=depth)
            cam.put(frame)
            seg.put(self._mask_cls(frame_stamp_ns=frame.stamp_ns, frame_seq=frame.seq, mask=self.mask, probability=self.mask * 255,
                                   face=np.zeros_like(self.mask), face_ok=False, plane_ok=True, plane_point=np.zeros(3), plane_normal=np.array([0, 0, -1.0]),
                                   infer_ms=0.0, refine_ms=0.0))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def launch_chromium(playwright):
    return playwright.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)


class SystemUnderTest:
    """`hairbot up` on a fresh router port, every service or those in `services` (comma-separated);
    the page on `self.port`. `extra_sets`: more `--set` overrides. The log folder holds each service's log."""

    def __init__(self, log_dir: Path, settings_file: Path, extra_sets: tuple[str, ...] = (), start_timeout_s: float = 150.0,
                 services: str = ""):
        self.port, self.router_port = free_port(), free_port()
        self.certs = log_dir.parent / f"{log_dir.name}-certs"  # empty: `hairbot up` makes them, as on a machine's first start
        endpoint = f'["{self.endpoint}"]'
        self.env = dict(os.environ, HAIRBOT__BUS__CONNECT=endpoint, HAIRBOT__ROUTER__LISTEN=endpoint,
                        HAIRBOT__BUS__CERTS_DIR=str(self.certs), PYTHONUNBUFFERED="1")
        self.argv = [sys.executable, "-m", "tools.cli", "up", "--log-dir", str(log_dir), "--start-timeout", str(start_timeout_s),
                     "--set", f"ui_bridge.port={self.port}", "--set", f"ui_bridge.settings_file={settings_file}",
                     *[a for s in extra_sets for a in ("--set", s)], *(["--services", services] if services else [])]
        self.log_dir, self.start_timeout_s = log_dir, start_timeout_s
        self.output: list[str] = []
        self.proc: subprocess.Popen | None = None

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}/"

    @property
    def endpoint(self) -> str:
        return f"tls/127.0.0.1:{self.router_port}"

    def bus_settings(self, identity: str = ""):
        """A bus of this system for the test or benchmark itself; `identity`: the role whose messages
        it sends (the router's access control drops the rest), else the terminal client's."""
        from common.bus import BusSettings

        return BusSettings(connect=[self.endpoint], certs_dir=str(self.certs), identity=identity)

    def __enter__(self) -> Self:
        self.proc = subprocess.Popen(self.argv, cwd=REPO, env=self.env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        threading.Thread(target=lambda: self.output.extend(iter(self.proc.stdout.readline, "")), daemon=True).start()
        deadline = time.monotonic() + self.start_timeout_s + 10
        while not any("services up after" in line for line in self.output):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                self.__exit__(None, None, None)
                raise RuntimeError(f"hairbot up did not come up:\n{''.join(self.output[-40:])}")
            time.sleep(0.2)
        return self

    def __exit__(self, *exc) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


def hair_points(mask: np.ndarray, margin_px: int = 12, rows: int = 8) -> list[tuple[int, int]]:
    """(x, y) pixels at least `margin_px` inside the hair: on `rows` rows from top to bottom, the middle
    of each row's hair first, then its left and right quarters."""
    inner = cv2.erode(mask.astype(np.uint8), np.ones((2 * margin_px + 1, 2 * margin_px + 1), np.uint8))
    ys, xs = np.nonzero(inner)
    if len(ys) == 0:
        return []
    picks: list[list[tuple[int, int]]] = []
    for row in np.unique(np.linspace(ys.min(), ys.max(), rows).astype(int)):
        near = np.nonzero(np.abs(ys - row) <= 2)[0]
        if len(near):
            order = near[np.argsort(xs[near])]
            picks.append([(int(xs[k]), int(ys[k])) for k in (order[len(order) // 2], order[len(order) // 4], order[3 * len(order) // 4])])
    return [p for per_row in zip(*picks) for p in per_row]


def off_hair_point(mask: np.ndarray, margin_px: int = 40) -> tuple[int, int]:
    """An (x, y) pixel at least `margin_px` away from any hair, nearest the image centre."""
    outside = cv2.erode((mask == 0).astype(np.uint8), np.ones((2 * margin_px + 1, 2 * margin_px + 1), np.uint8))
    ys, xs = np.nonzero(outside)
    if len(ys) == 0:
        raise ValueError("no pixel that far from the hair")
    h, w = mask.shape
    k = int(np.argmin((xs - w / 2) ** 2 + (ys - h / 2) ** 2))
    return int(xs[k]), int(ys[k])


def click_pixel(page, x: float, y: float, frame_w: int = 640, frame_h: int = 480) -> None:
    """Click image pixel (x, y) of the camera view, wherever and however large the page shows it."""
    page.evaluate("window.scrollTo(0, 0)")  # the view is at the top; scrolled, the sticky bar could cover it
    box = page.get_by_label("camera view").bounding_box()
    page.mouse.click(box["x"] + (x + 0.5) * box["width"] / frame_w, box["y"] + (y + 0.5) * box["height"] / frame_h)


def head_tracking_sets(folder: Path) -> tuple[str, ...]:
    """`hairbot up` settings for head tracking: the simulated Kinect mounted (it films where the arm
    was set up for), a head reference taken there on a first run of the camera and the segmenter
    (the person where the arm was set up for, as `hairbot head-reference` takes it), and
    `safety.follow_head` on."""
    from common.bus import open_bus
    from common.jaco.safety_settings import SafetySettings
    from tools.head_reference import take_reference

    mounted = ("sim.camera_follows_head=false",)
    path = folder / "head_reference.npz"
    with SystemUnderTest(folder / "reference-logs", folder / "reference-ui.json", extra_sets=mounted,
                         services="camera_kinect,segmenter") as sut, \
            open_bus(sut.bus_settings(), "head_tracking_sets", alive=False) as bus:
        reference, _, _ = take_reference(bus, SafetySettings().head_centre, 60.0)
    reference.save(path)
    return (*mounted, f"segmenter.head_reference={path}", "safety.follow_head=true")
