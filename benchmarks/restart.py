"""`hairbot bench restart`: how long the system is without a service that crashed.

`hairbot up` on the simulated default (every service, the default TLS bus); each service in turn
and then the router are killed with SIGKILL, `--runs` times each (default 2), once the system has
been steady. Measured from the kill: until `hairbot up` starts the process again (its back-off:
1 s after a first crash), and until the service's liveliness token is back on the bus (it has
loaded its models and its loop runs); for the router, until every service is alive on it again.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import psutil

from benchmarks.cli import machine_speed_ms, percentiles_ms
from benchmarks.page_driver import SystemUnderTest
from common.bus import open_bus
from services import SERVICES

BACK_UP_TIMEOUT_S = 120.0


def _process(up_pid: int, name: str) -> psutil.Process:
    for child in psutil.Process(up_pid).children(recursive=True):
        try:
            argv = child.cmdline()
        except psutil.NoSuchProcess:
            continue
        if "tools.cli" in argv and argv[argv.index("tools.cli") + 1:argv.index("tools.cli") + 3] == ["run", name]:
            return child
    raise RuntimeError(f"no `hairbot run {name}` process under hairbot up")


def _alive(bus) -> set[str]:
    try:
        return set(bus.alive_services(timeout=0.5))
    except Exception:  # the router is down: nobody is visible
        return set()


def _kill_and_wait(sut: SystemUnderTest, bus, name: str) -> tuple[float, float]:
    """(s until hairbot up started it again, s until it is alive on the bus again)."""
    victim = _process(sut.proc.pid, name)
    wanted = set(SERVICES) if name == "router" else {name}
    seen = len(sut.output)  # only what hairbot up says after this kill
    killed = time.monotonic()
    victim.kill()
    while wanted <= _alive(bus) and name != "router":  # its token goes first (liveliness follows the session)
        if time.monotonic() - killed > 10:
            break
        time.sleep(0.02)
    respawned = None
    while time.monotonic() - killed < BACK_UP_TIMEOUT_S:
        if respawned is None and any(f"{name} started again" in line for line in sut.output[seen:]):
            respawned = time.monotonic() - killed
        if respawned is not None and wanted <= _alive(bus):
            return respawned, time.monotonic() - killed
        time.sleep(0.05)
    raise RuntimeError(f"{name} not back within {BACK_UP_TIMEOUT_S:.0f} s:\n{''.join(sut.output[-20:])}")


def bench_command(args: argparse.Namespace) -> dict:
    runs = max(1, int(getattr(args, "runs", None) or 2))
    speed_ms = machine_speed_ms()
    results: dict[str, list[tuple[float, float]]] = {name: [] for name in (*SERVICES, "router")}
    with tempfile.TemporaryDirectory(prefix="hairbot-bench-restart-") as tmp, \
            SystemUnderTest(Path(tmp) / "logs", Path(tmp) / "ui.json") as sut, \
            open_bus(sut.bus_settings(), "bench_restart", alive=False) as bus:
        for _ in range(runs):
            for name in results:
                time.sleep(3.0)  # steady: the last restart's models loaded, its first frames through
                results[name].append(_kill_and_wait(sut, bus, name))
    rows = []
    for name, got in results.items():
        respawn, back = percentiles_ms([g[0] * 1e3 for g in got]), percentiles_ms([g[1] * 1e3 for g in got])
        rows.append({"killed": name, "runs": len(got), "started again p50 (s)": respawn["p50_ms"] / 1e3,
                     "alive again p50 (s)": back["p50_ms"] / 1e3, "alive again max (s)": back["max_ms"] / 1e3})
    notes = ["`hairbot up` on the simulated default (TLS, access control); SIGKILL of one process at a time, 3 s "
             "after the last one was back",
             "started again: hairbot up's back-off (1 s after a first crash, doubling for crashes in a row) plus "
             "noticing the exit (it polls every 0.5 s); a service killed again within 60 s of its restart waits 2 s",
             "alive again: its liveliness token on the bus (the router: every service's), i.e. models loaded and the loop running",
             f"this machine's speed just before: a 3-million-step Python loop took {speed_ms:.0f} ms"]
    return {"rows": rows, "notes": notes}
