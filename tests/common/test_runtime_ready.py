"""A service is announced (liveliness) only once its loop runs, not while it loads."""

from __future__ import annotations

import logging
import threading
import time

from common.bus import open_bus
from common.config import Config
from common.runtime import ServiceContext


def _listed(bus, name: str, timeout_s: float = 3.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if name in bus.alive_services(timeout=0.5):
            return True
    return False


def test_liveliness_waits_for_the_first_running_check(bus_settings):
    with open_bus(bus_settings, "watcher", alive=False) as watcher, open_bus(bus_settings, "planner", alive=False) as bus:
        ctx = ServiceContext("planner", None, Config({}), bus, logging.getLogger("t"), threading.Event())
        assert not _listed(watcher, "planner", 1.5), "announced before its loop began"
        assert ctx.running()
        assert _listed(watcher, "planner")
        ctx.stop_event.set()
        assert not ctx.running()
