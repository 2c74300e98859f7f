"""The heartbeat watchdog on a fake clock."""

from __future__ import annotations

from common.messages import Heartbeat
from services.arm_jaco.watchdog import HeartbeatWatchdog


def test_silence_longer_than_the_timeout_expires_and_only_the_watched_trajectory_counts():
    w = HeartbeatWatchdog(0.5)
    assert not w.expired(100.0), "nothing watched yet"
    w.arm("t1", 10.0)
    assert not w.expired(10.5), "the accept counts as the first beat"
    assert w.expired(10.51)
    w.beat(Heartbeat(source="ui", trajectory_id="t1"), 10.4)
    assert not w.expired(10.85) and w.expired(10.91)
    w.beat(Heartbeat(source="ui", trajectory_id="other"), 10.9)
    assert w.expired(10.95), "a heartbeat for another trajectory keeps nothing alive"
    assert abs(w.silence_s(10.95) - 0.55) < 1e-9
    w.disarm()
    assert not w.expired(99.0)
