"""A page never gets a queue: one slot per kind of update, one frame in flight, urgent kinds first."""

import asyncio
import json

import pytest

from services.ui_bridge.page_client import PageClient


class FakeSocket:
    def __init__(self):
        self.sent: list = []

    async def send_str(self, data):
        self.sent.append(json.loads(data))

    async def send_bytes(self, data):
        self.sent.append(data)


async def _settle():
    for _ in range(5):
        await asyncio.sleep(0)


def _run(body):
    asyncio.run(body())


def test_only_the_newest_of_each_kind_is_sent_and_urgent_kinds_go_first():
    async def body():
        ws = FakeSocket()
        client = PageClient(1, ws)
        for n in range(5):
            client.offer("arm", {"type": "arm", "n": n})
        client.offer("session", {"type": "session", "n": 0})
        frames = []

        async def next_frame(have):
            frames.append(have)

        task = asyncio.create_task(client.pump(next_frame))
        await _settle()
        assert ws.sent == [{"type": "session", "n": 0}, {"type": "arm", "n": 4}]
        client.close()
        await task
    _run(body)


def test_a_frame_goes_out_only_after_the_page_acknowledged_the_last_one():
    async def body():
        ws = FakeSocket()
        client = PageClient(1, ws)
        latest = {"seq": 1}

        async def next_frame(have):
            return None if have == latest["seq"] else (latest["seq"], f"frame{latest['seq']}".encode())

        task = asyncio.create_task(client.pump(next_frame))
        client.wake()
        await _settle()
        assert ws.sent == [b"frame1"]
        for seq in (2, 3, 4):  # frames arrive while the page is still drawing frame 1
            latest["seq"] = seq
            client.wake()
            await _settle()
        assert ws.sent == [b"frame1"]
        client.frame_acked()
        await _settle()
        assert ws.sent == [b"frame1", b"frame4"]  # the newest, never the ones in between
        client.close()
        await task
    _run(body)


def test_ping_age_counts_from_the_last_message():
    now = [10.0]
    client = PageClient(1, FakeSocket(), clock=lambda: now[0])
    now[0] = 10.25
    assert client.ping_age() == pytest.approx(0.25)
    client.heard()
    assert client.ping_age() == 0.0


def test_unknown_update_kinds_are_a_bug():
    with pytest.raises(ValueError, match="unknown update kind"):
        PageClient(1, FakeSocket()).offer("gossip", {})
