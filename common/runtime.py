"""The one shape every service has: parse config, open the bus, run the loop, shut down on a signal.

A service is a module (`services/NAME/main.py`) with a `Settings` dataclass (its config section)
and `run(ctx: ServiceContext)`, a loop that returns once `ctx.running()` turns false. `serve()`
wraps it: config, logging, one Zenoh session, a liveliness token, stats once a second, rerun,
and SIGINT/SIGTERM handling (a second signal, or 2 s without the loop returning, ends the process).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import logging
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass
from types import ModuleType
from typing import Any

from common.bus import Bus, BusSettings, open_bus
from common.config import Config
from common.errors import ConfigError, HairbotError
from common.messages import ServiceStats
from common.wire import spec

SHUTDOWN_GRACE_S = 2.0


@dataclass(kw_only=True)
class LogSettings:
    """[log]: how services log."""

    level: str = spec("info", choices=("debug", "info", "warning", "error"))
    format: str = spec("text", choices=("text", "json"), doc="json: one object per line, for log collectors")


@dataclass(kw_only=True)
class PrioritySettings:
    """[priority]: each service's CPU priority as a nice value (0 normal, 19 lowest).

    The camera and the segmenter take every cycle they get, so on a small machine a click's
    planning would otherwise wait for a core behind them (plans took 2-3x their CPU time in wall
    time); at 10 they run on what the others leave. The arm driver and the page's STOP stay at 0."""

    camera_kinect: int = spec(10, lo=0, hi=19)
    segmenter: int = spec(10, lo=0, hi=19)
    planner: int = spec(0, lo=0, hi=19)
    trajectory: int = spec(0, lo=0, hi=19)
    arm_jaco: int = spec(0, lo=0, hi=19)
    ui_bridge: int = spec(0, lo=0, hi=19)


def lower_priority(nice: int) -> None:
    """Run this process at `nice` or lower: each thread (Linux nices threads one by one; those
    started later inherit their creator's) and its session's scheduling group. Where the kernel
    groups processes by session (autogroup; every service the launcher starts is a session of its
    own), a thread's nice weighs only against its own group's threads: the group's nice is what
    yields to the other services."""
    if nice <= os.getpriority(os.PRIO_PROCESS, 0):
        return
    threads = [int(t) for t in os.listdir("/proc/self/task")] if os.path.isdir("/proc/self/task") else [0]
    for tid in threads:  # the math libraries' pools started at import
        with contextlib.suppress(OSError):  # a thread that ended meanwhile
            os.setpriority(os.PRIO_PROCESS, tid, nice)
    # The group is the whole session's: only a service that leads its own session (as the launcher
    # starts them) sets it, never a terminal's that `hairbot run` was typed into.
    if os.getsid(0) == os.getpid():
        with contextlib.suppress(OSError), open("/proc/self/autogroup", "w") as group:  # absent without autogroup
            group.write(str(nice))


def queued_ns() -> int:
    """Nanoseconds this thread has spent ready to run but waiting for a core (Linux schedstat; 0
    where the kernel does not say): a stage's wall time minus its CPU time, where that was the wait."""
    try:
        with open("/proc/thread-self/schedstat") as stat:
            return int(stat.read().split()[1])
    except (OSError, IndexError, ValueError):
        return 0


class _Formatter(logging.Formatter):
    def __init__(self, service: str, as_json: bool):
        super().__init__()
        self.service, self.as_json = service, as_json

    def format(self, record: logging.LogRecord) -> str:
        ts = time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime(record.created)) + f".{int(record.msecs):03d}Z"
        text = record.getMessage()
        if record.exc_info:
            text += "\n" + self.formatException(record.exc_info)
        if self.as_json:
            return json.dumps({"ts": ts, "service": self.service, "level": record.levelname.lower(),
                               "logger": record.name, "msg": text})
        return f"{ts} {self.service:<13} {record.levelname:<7} {text}"


def setup_logging(service: str, settings: LogSettings) -> logging.Logger:
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(_Formatter(service, settings.format == "json"))
    root = logging.getLogger()
    root.handlers[:] = [handler]
    root.setLevel(settings.level.upper())
    return logging.getLogger(f"hairbot.{service}")


@dataclass
class ServiceContext:
    name: str
    settings: Any
    config: Config
    bus: Bus
    log: logging.Logger
    stop_event: threading.Event
    announced: bool = False

    def running(self) -> bool:
        """Whether to go on. The first call means the service's loop has begun, after its subscriptions
        and its model: only then does it declare its liveliness token, so "up" means ready to serve."""
        if not self.announced and not self.stop_event.is_set():
            self.bus.declare_alive()
            self.announced = True
        return not self.stop_event.is_set()

    def sleep(self, seconds: float) -> bool:
        """Sleep unless asked to stop; returns whether the service is still running."""
        return not self.stop_event.wait(seconds)


def inputs_of(service: str) -> list[str]:
    """The topics `service` subscribes to, from the contract in common.topics."""
    from common.topics import TOPICS

    return [t.name for t in TOPICS.values() if service in t.subscribers]


def consume(ctx: ServiceContext) -> None:
    """Loop for a service whose logic lands later: subscribes to its inputs, validates and drops them."""
    inbox = ctx.bus.inbox(*inputs_of(ctx.name))
    ctx.log.info("waiting on %s (no output yet)", ", ".join(inputs_of(ctx.name)))
    while ctx.running():
        inbox.get(timeout=0.1)


def _publish_stats(ctx: ServiceContext) -> None:
    pub = ctx.bus.publisher("service/stats")
    c = ctx.bus.counters
    while ctx.sleep(1.0):
        pub.put(ServiceStats(service=ctx.name, received=dict(c.received), dropped=dict(c.dropped),
                             published=dict(c.published)))


def _install_signals(stop: threading.Event, log: logging.Logger) -> None:
    def on_signal(signum: int, _frame: Any) -> None:
        if stop.is_set():
            os._exit(130)  # second signal: the user means it
        log.info("received %s, stopping", signal.Signals(signum).name)
        stop.set()
        # A loop stuck in a native call must not keep the process alive past the grace period.
        timer = threading.Timer(SHUTDOWN_GRACE_S, lambda: os._exit(1))
        timer.daemon = True
        timer.start()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)


def serve(name: str, module: ModuleType, config: Config) -> int:
    """Run service `name`, whose main module is `module`, until a signal; returns the exit code."""
    log = setup_logging(name, config.section("log", LogSettings))
    try:
        settings = config.section(name, module.Settings)
        bus_settings = config.section("bus", BusSettings)
        nice = getattr(config.section("priority", PrioritySettings), name)
    except ConfigError as exc:
        log.error("bad config: %s", exc)
        return 2
    lower_priority(nice)  # before the bus's and the service's threads start: they inherit it
    stop = threading.Event()
    _install_signals(stop, log)
    try:
        with open_bus(bus_settings, name, alive=False) as bus:  # alive once its loop runs: ctx.running()
            from common import observe  # rerun is heavy: only imported by processes that run

            observe.attach(bus, config.section("rerun", observe.RerunSettings))
            ctx = ServiceContext(name, settings, config, bus, log, stop)
            threading.Thread(target=_publish_stats, args=(ctx,), daemon=True, name="stats").start()
            log.info("started (%s)", ", ".join(f"{f.name}={getattr(settings, f.name)!r}" for f in dataclasses.fields(settings)))
            module.run(ctx)
    except HairbotError as exc:
        log.error("%s", exc)
        return 1
    log.info("stopped")
    return 0
