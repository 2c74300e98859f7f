"""The ui_bridge service as a real process on a real router, the page played by a WebSocket client and
every other service by the test: the bus contract end to end, without a browser."""

from __future__ import annotations

import asyncio
import json
import signal
import struct
import subprocess
import sys
import time

import aiohttp
import numpy as np
import pytest

from common.messages import ArmEvent, PathCandidate, TrajectoryPreview, trajectory_hash
from services.ui_bridge.stroke_session import LAPSE_REASON, STOP_REASON
from tests.conftest import REPO, free_port, hairbot, wait_port
from tests.services.ui_bridge.fake_world import OFF_HAIR, ON_HAIR, FakeWorld


@pytest.fixture(scope="module")
def bridge(router_env, tmp_path_factory):
    port = free_port()
    settings_file = tmp_path_factory.mktemp("ui") / "ui.json"
    proc = subprocess.Popen(hairbot("run", "ui_bridge", "--set", f"ui_bridge.port={port}", "--set", f"ui_bridge.settings_file={settings_file}"),
                            cwd=REPO, env=router_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        wait_port(port, 30)
        yield port, settings_file
    finally:
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=10)
        assert proc.returncode == 0, out


@pytest.fixture
def world(bus_settings):
    with FakeWorld(bus_settings) as w:
        yield w


class Page:
    """What app.js does on the wire: ack every frame, ping every 100 ms (until `frozen`), keep the latest of each update."""

    def __init__(self, ws):
        self.ws, self.latest, self.frame, self.frozen = ws, {}, None, False

    async def run(self):
        async def read():
            async for msg in self.ws:
                if msg.type == aiohttp.WSMsgType.BINARY:
                    n = struct.unpack("<I", msg.data[:4])[0]
                    self.frame = json.loads(msg.data[4:4 + n])
                    if not self.frozen:
                        await self.ws.send_str(json.dumps({"type": "frame_ack", "seq": self.frame["seq"]}))
                else:
                    m = json.loads(msg.data)
                    self.latest[m["type"]] = m

        async def ping():
            while True:
                await asyncio.sleep(0.1)
                if not self.frozen:
                    await self.ws.send_str('{"type": "ping"}')
        await asyncio.gather(read(), ping())

    async def until(self, predicate, timeout=5.0, what="the page state"):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return
            await asyncio.sleep(0.02)
        raise AssertionError(f"timed out waiting for {what}; latest: {json.dumps(self.latest)[:600]}")

    def session(self):
        return self.latest.get("session", {})


def with_page(port, body):
    async def main():
        async with aiohttp.ClientSession() as http:
            async with http.ws_connect(f"http://127.0.0.1:{port}/ws") as ws:
                page = Page(ws)
                task = asyncio.create_task(page.run())
                try:
                    await page.until(lambda: page.frame is not None and page.frame["mask"], 15, "a frame with the hair mask")
                    await body(page)
                finally:
                    task.cancel()
    asyncio.run(main())


def _answers(req):
    points = np.array([[req.x, req.y], [req.x + 1, req.y + 8]], np.float32)
    cand = PathCandidate(frame_stamp_ns=0, frame_seq=req.frame_seq, request_id=req.request_id, path_id="p1", ok=True,
                         method=req.method, points=points)
    q, poses = np.zeros((50, 6)), np.tile(np.eye(4), (2, 1, 1))
    poses[:, 2, 3] = 1.0
    prev = TrajectoryPreview(frame_stamp_ns=0, frame_seq=req.frame_seq, trajectory_id="t1", path_id="p1", request_id=req.request_id,
                             ok=True, content_hash=trajectory_hash("t1", 0.02, q, poses), dt=0.02, q=q, comb_poses=poses, duration_s=1.0,
                             peak_joint_speed=np.zeros(6), peak_comb_speed=0.05, expected_force_n=2.0)
    return cand, prev


def test_pick_accept_heartbeat_and_the_page_going_silent(bridge, world):
    port, _ = bridge

    async def body(page):
        await page.ws.send_str(json.dumps({"type": "pick", "x": OFF_HAIR[0], "y": OFF_HAIR[1], "frame_seq": page.frame["seq"]}))
        await page.until(lambda: "not on the hair" in page.session().get("notice", ""), what="the off-hair message")
        assert world.of("path/request") == []
        seq = page.frame["seq"]
        await page.ws.send_str(json.dumps({"type": "pick", "x": ON_HAIR[0], "y": ON_HAIR[1], "frame_seq": seq, "click_id": "c1"}))
        req = await asyncio.to_thread(world.wait_for, "path/request")
        assert (req.x, req.y, req.frame_seq) == (*ON_HAIR, seq)
        cand, prev = _answers(req)
        world.publish("path/candidate", cand)
        world.publish("arm/trajectory", prev)
        await page.until(lambda: page.session().get("phase") == "review", what="the preview")
        shown = page.session()["preview"]
        await page.ws.send_str(json.dumps({"type": "accept", "trajectory_id": shown["trajectory_id"], "content_hash": shown["content_hash"]}))
        decision = await asyncio.to_thread(world.wait_for, "arm/decision")
        assert (decision.trajectory_id, decision.content_hash, decision.accept, decision.source) == ("t1", prev.content_hash, True, "ui")
        world.publish("arm/event", ArmEvent(trajectory_id="t1", event="started"))
        t0 = time.monotonic()
        await asyncio.sleep(1.0)
        beats = world.of("ui/heartbeat", since=t0)
        assert 8 <= len(beats) <= 12, f"{len(beats)} heartbeats in 1 s"
        assert all(m.trajectory_id == "t1" and m.source == "ui" for _, m in beats)
        page.frozen = True  # a hiccup shorter than the arm's watchdog: heartbeats pause, and resume with the pings
        hiccup_at = time.monotonic()
        await asyncio.sleep(0.45)
        page.frozen = False
        await asyncio.sleep(0.4)
        times = [t for t, _ in world.of("ui/heartbeat", since=hiccup_at - 0.3)]
        # Beats come every 0.1 s; a 0.45 s silence against the 0.3 s lapse pauses them for ~0.15-0.25 s
        # on top of that (the lapse is checked every 0.1 s), so a gap past 0.15 s is the pause.
        assert max(np.diff(times)) > 0.15, "heartbeats went on while the page was silent"
        assert times[-1] > hiccup_at + 0.6, "heartbeats did not resume with the pings"
        page.frozen = True  # for good: heartbeats stop at once, STOP follows past the arm's watchdog
        frozen_at = time.monotonic()
        stop = await asyncio.to_thread(world.wait_for, "arm/stop", lambda m: m.reason == LAPSE_REASON, 3.0, frozen_at)
        assert stop.source == "ui"
        stop_at = world.of("arm/stop", since=frozen_at)[0][0]
        assert 0.9 < stop_at - frozen_at < 1.4
        last_beat = max(t for t, _ in world.of("ui/heartbeat", since=frozen_at - 1))
        assert last_beat - frozen_at < 0.45  # pings 0.3 s overdue, checked every 0.1 s: inside the arm's 0.5 s
    with_page(port, body)


def test_stop_reaches_the_bus_at_once(bridge, world):
    port, _ = bridge

    async def body(page):
        sent = time.monotonic()
        await page.ws.send_str('{"type": "stop"}')
        stop = await asyncio.to_thread(world.wait_for, "arm/stop", lambda m: m.reason == STOP_REASON, 2.0, sent)
        assert stop.source == "ui"
        # page -> bridge -> router -> this process: tens of ms; bounded here by the arm's watchdog period,
        # as this 2-core machine is shared and a loaded scheduler can hold any of the four for a while
        assert world.of("arm/stop", since=sent)[0][0] - sent < 0.5
    with_page(port, body)


def test_a_service_going_down_disables_picking_and_names_it(bridge, world):
    port, _ = bridge

    async def body(page):
        world.down("planner")
        await page.until(lambda: "planner" in page.latest.get("services", {}).get("blocked", {}).get("pick", ""), what="planner down")
        assert [s["name"] for s in page.latest["services"]["services"] if not s["up"]] == ["planner"]
        since = time.monotonic()
        await page.ws.send_str(json.dumps({"type": "pick", "x": ON_HAIR[0], "y": ON_HAIR[1], "frame_seq": page.frame["seq"]}))
        await page.until(lambda: "planner" in page.session().get("notice", ""), what="the refusal")
        await asyncio.sleep(0.3)
        assert world.of("path/request", since=since) == []
        world.up("planner")
        await page.until(lambda: page.latest["services"]["blocked"]["pick"] == "", what="planner back")
    with_page(port, body)


def test_settings_are_published_and_saved(bridge, world):
    port, settings_file = bridge

    async def body(page):
        since = time.monotonic()
        await page.ws.send_str(json.dumps({"type": "settings", "values": {"comb_speed_m_s": 0.12, "method": "straight"}}))
        got = await asyncio.to_thread(world.wait_for, "ui/settings", lambda m: m.comb_speed_m_s == 0.12, 2.0, since)
        assert got.method == "straight"
        assert json.loads(settings_file.read_text())["comb_speed_m_s"] == 0.12
        await asyncio.sleep(1.2)  # and again once a second, unchanged
        assert len(world.of("ui/settings", since=since)) >= 2
    with_page(port, body)


def test_the_service_refuses_a_public_address_without_a_token():
    out = subprocess.run([sys.executable, "-m", "tools.cli", "run", "ui_bridge", "--set", "ui_bridge.host=0.0.0.0"],
                         cwd=REPO, capture_output=True, text=True, timeout=60, check=False)
    assert out.returncode != 0
    assert "would let other machines drive the arm: set [ui_bridge] token" in out.stderr
