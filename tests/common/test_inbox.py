"""The inbox's order and what it says is waiting, without a network (the samples' payloads)."""

from __future__ import annotations

import logging

from common.bus import Counters, Inbox, RateLimitedLog
from common.topics import TOPICS

from .samples import samples


class Sample:
    """What Zenoh hands a subscriber: a payload with to_bytes()."""

    def __init__(self, data: bytes):
        self.payload = type("Payload", (), {"to_bytes": lambda _self: data})()


def test_streams_never_count_as_commands_waiting():
    inbox = Inbox(Counters(), RateLimitedLog(logging.getLogger("test")))
    feed = {name: inbox._add(TOPICS[name]) for name in ("arm/state", "path/candidate", "arm/stop")}
    payload = {name: samples()[name].encode() for name in feed}

    feed["arm/state"](Sample(payload["arm/state"]))
    assert not inbox.commands_waiting(), "arm/state comes at 100 Hz: it must not keep the probes from running"
    feed["path/candidate"](Sample(payload["path/candidate"]))
    feed["arm/stop"](Sample(payload["arm/stop"]))
    assert inbox.commands_waiting()
    assert [inbox.get(0).topic for _ in range(3)] == ["arm/stop", "path/candidate", "arm/state"], "stop, commands, streams"
    assert not inbox.commands_waiting() and inbox.get(0) is None


def test_a_stream_may_keep_its_newest_few():
    inbox = Inbox(Counters(), RateLimitedLog(logging.getLogger("test")))
    feed = inbox._add(TOPICS["hair/mask"], keep=3)
    mask = samples()["hair/mask"]

    for seq in range(5):
        feed(Sample(type(mask)(**{**mask.__dict__, "frame_seq": seq}).encode()))
    assert [inbox.get(0).message.frame_seq for _ in range(3)] == [2, 3, 4] and inbox.get(0) is None
