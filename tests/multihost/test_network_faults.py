"""Three "hosts" on this machine (issue 25): network namespaces joined by veth links, the bus over
Zenoh TLS with mutual authentication and access control between them.

    wheelchair: the router, the sim camera, the planner, the trajectory service, the sim arm
    GPU box:    the segmenter
    tablet:     the page's bridge, and `hairbot stroke --accept` as the one who accepts
    (the test itself watches from this machine's own namespace over a fourth link, as an app)

A stroke runs; the tablet's and the GPU box's links are cut: the arm stops within the watchdog
time. The links come back: the segmenter's masks come back and a stroke from the tablet runs to
the end, nothing restarted. Then heavy loss on the tablet's link during a stroke (tc netem, or a
starved token bucket where the kernel has no netem): the arm stops; the loss ends: a stroke runs
to the end. Skipped, with the reason, where namespaces
cannot be made (not root, no `ip`)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time

import pytest

from common.bus import BusSettings, open_bus
from tests.conftest import REPO

START = "350,190"  # on the hair of the still default person, a stroke the arm can comb (left view)
STOP_WITHIN_S = 0.6
TAG = f"{os.getpid() % 100000}"
NS = {"wheel": f"hbw{TAG}", "gpu": f"hbg{TAG}", "tablet": f"hbt{TAG}"}
# (namespace a, namespace b or None for this one, subnet): a is the wheelchair side, .1
LINKS = (("wheel", "gpu", "10.77.1"), ("wheel", "tablet", "10.77.2"), ("wheel", None, "10.77.3"))


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check)


def _can_make_namespaces() -> str:
    if shutil.which("ip") is None:
        return "no `ip` command (iproute2)"
    if os.geteuid() != 0:
        return "network namespaces need root"
    probe = f"hbprobe{TAG}"
    made = _ip("netns", "add", probe, check=False)
    if made.returncode != 0:
        return f"cannot make a network namespace: {made.stderr.strip()}"
    _ip("netns", "del", probe, check=False)
    return ""


pytestmark = pytest.mark.skipif(bool(_can_make_namespaces()), reason=_can_make_namespaces() or "-")


def _veth(side: str, other: str | None) -> tuple[str, str]:
    return f"v{TAG}{side[0]}{(other or 'h')[0]}", f"v{TAG}{(other or 'h')[0]}{side[0]}"


@pytest.fixture(scope="module")
def hosts(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("hosts")
    certs = tmp / "certs"
    made = subprocess.run([sys.executable, "-m", "tools.cli", "certs", str(certs), "--hosts", "10.77.1.1,10.77.2.1,10.77.3.1"],
                          cwd=REPO, capture_output=True, text=True)
    assert made.returncode == 0, made.stderr
    for ns in NS.values():
        _ip("netns", "add", ns)
        _ip("-n", ns, "link", "set", "lo", "up")
    for a, b, net in LINKS:
        va, vb = _veth(a, b)
        _ip("link", "add", va, "type", "veth", "peer", "name", vb)
        _ip("link", "set", va, "netns", NS[a])
        _ip("-n", NS[a], "addr", "add", f"{net}.1/24", "dev", va)
        _ip("-n", NS[a], "link", "set", va, "up")
        if b is not None:
            _ip("link", "set", vb, "netns", NS[b])
            _ip("-n", NS[b], "addr", "add", f"{net}.2/24", "dev", vb)
            _ip("-n", NS[b], "link", "set", vb, "up")
        else:
            _ip("addr", "add", f"{net}.2/24", "dev", vb)
            _ip("link", "set", vb, "up")
    procs: dict[str, subprocess.Popen] = {}
    logs = tmp / "logs"
    logs.mkdir()

    def start(name: str, host: str, router: str, *argv: str) -> subprocess.Popen:
        env = dict(os.environ, PYTHONUNBUFFERED="1", HAIRBOT__BUS__CERTS_DIR=str(certs),
                   HAIRBOT__BUS__CONNECT=f'["tls/{router}:7447"]', HAIRBOT__ROUTER__LISTEN='["tls/0.0.0.0:7447"]',
                   HAIRBOT_LOG_DIR=str(logs), HAIRBOT__UI_BRIDGE__SETTINGS_FILE=str(tmp / "ui.json"))
        with (logs / f"{name}.out").open("w") as out:
            return subprocess.Popen(["ip", "netns", "exec", NS[host], sys.executable, "-m", "tools.cli", *argv], cwd=REPO,
                                    env=env, stdout=out, stderr=subprocess.STDOUT)

    still = ("--set", "sim.motion=0")
    try:
        procs["router"] = start("router", "wheel", "127.0.0.1", "run", "router")
        time.sleep(2.0)
        for name in ("camera_kinect", "planner", "trajectory", "arm_jaco"):
            procs[name] = start(name, "wheel", "127.0.0.1", "run", name, *still)
        procs["segmenter"] = start("segmenter", "gpu", "10.77.1.1", "run", "segmenter", *still)
        procs["ui_bridge"] = start("ui_bridge", "tablet", "10.77.2.1", "run", "ui_bridge", *still)
        yield start, certs, procs, logs
    finally:
        for p in procs.values():
            p.terminate()
        for p in procs.values():
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
        for ns in NS.values():
            _ip("netns", "del", ns, check=False)
        _ip("link", "del", _veth("wheel", None)[1], check=False)


class Watch:
    """The test's view of the bus, from this machine's namespace, as an app."""

    def __init__(self, certs):
        self._cm = open_bus(BusSettings(connect=["tls/10.77.3.1:7447"], certs_dir=str(certs), identity="app",
                                        connect_timeout_s=30.0), "watch", alive=False)
        self.bus = self._cm.__enter__()
        self.inbox = self.bus.inbox("arm/state", "arm/event", "hair/mask")
        self.log: list[tuple[float, str, object]] = []

    def pump(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            got = self.inbox.get(timeout=0.02)
            if got is not None:
                self.log.append((time.monotonic(), got.topic, got.message))

    def until(self, what, timeout: float, why: str):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.pump(0.05)
            found = what()
            if found:
                return found
        raise AssertionError(f"timed out waiting for {why}")

    def events(self, since: float) -> list:
        return [m for t, n, m in self.log if n == "arm/event" and t >= since]

    def close(self):
        self._cm.__exit__(None, None, None)


def _set_link(host: str, up: bool) -> None:
    _ip("-n", NS["wheel"], "link", "set", _veth("wheel", host)[0], "up" if up else "down")


def _degrade(host: str, on: bool) -> None:
    """Heavy loss both ways on the link between the wheelchair and `host`: tc netem's 90 % loss where
    the kernel has netem; where it does not (this machine's kernel lacks sch_netem), a token bucket
    starved to 800 bit/s with a 20 ms queue, which drops nearly everything the bus sends."""
    for ns, device in ((NS["wheel"], _veth("wheel", host)[0]), (NS[host], _veth("wheel", host)[1])):
        tc = ["ip", "netns", "exec", ns, "tc", "qdisc"]
        if not on:
            subprocess.run([*tc, "del", "dev", device, "root"], capture_output=True)
        elif subprocess.run([*tc, "add", "dev", device, "root", "netem", "loss", "90%"], capture_output=True).returncode != 0:
            subprocess.run([*tc, "add", "dev", device, "root", "tbf", "rate", "800bit", "burst", "1600", "latency", "20ms"],
                           check=True, capture_output=True)


def _stroke(start, name: str):
    return start(name, "tablet", "10.77.2.1", "stroke", "--start", START, "--accept", "--timeout", "120")


@pytest.mark.timeout(600)
def test_a_cut_link_stops_the_arm_and_the_system_recovers(hosts):
    start, certs, procs, logs = hosts
    watch = Watch(certs)
    try:
        watch.until(lambda: {"camera_kinect", "segmenter", "planner", "trajectory", "arm_jaco", "ui_bridge"}
                    <= set(watch.bus.alive_services(timeout=1.0)), 180, "every service on the three hosts")
        watch.until(lambda: any(n == "hair/mask" for _, n, _ in watch.log), 60, "hair masks from the GPU box")
        pids = {name: p.pid for name, p in procs.items()}

        # 1. The links cut during a stroke: the arm stops within the watchdog's time.
        since = time.monotonic()
        first = _stroke(start, "stroke1")
        watch.until(lambda: any(e.event == "started" for e in watch.events(since)), 120, "the first stroke to start")
        watch.pump(1.0)
        cut = time.monotonic()
        _set_link("tablet", False)
        _set_link("gpu", False)
        stopped = watch.until(lambda: next((t for t, n, m in watch.log if n == "arm/state" and t >= cut
                                            and m.status in ("stopping", "stopped", "idle")), None), 5, "the arm to stop")
        first.kill()
        print(f"the arm stopped {stopped - cut:.3f} s after the links were cut")
        assert stopped - cut <= STOP_WITHIN_S, f"stopped {stopped - cut:.2f} s after the cut"
        reasons = watch.until(lambda: [e.reason for e in watch.events(cut) if e.event == "stopped"], 5, "the stop's event")
        assert "heartbeat" in reasons[0].lower(), reasons

        # 2. The links back: the masks come back, a stroke runs to the end, nothing was restarted.
        _set_link("tablet", True)
        _set_link("gpu", True)
        back = time.monotonic()
        watch.until(lambda: any(n == "hair/mask" and t > back for t, n, _ in watch.log), 60, "masks again after the link is back")
        second = _stroke(start, "stroke2")
        assert second.wait(150) == 0, (logs / "stroke2.out").read_text()[-2000:]
        assert "done" in (logs / "stroke2.out").read_text()

        # 3. Heavy loss on the tablet's link during a stroke: the arm stops; the loss ends: a stroke runs.
        watch.pump(1.0)  # what came while the test waited on the second stroke is not news
        since = time.monotonic()
        third = _stroke(start, "stroke3")
        watch.until(lambda: any(e.event == "started" for e in watch.events(since)), 120, "the third stroke to start")
        _degrade("tablet", True)
        try:
            reasons = watch.until(lambda: [e.reason for e in watch.events(since) if e.event == "stopped"], 20, "the arm to stop on the bad link")
            assert "heartbeat" in reasons[0].lower(), reasons
        finally:
            _degrade("tablet", False)
        third.kill()
        fourth = _stroke(start, "stroke4")
        assert fourth.wait(150) == 0, (logs / "stroke4.out").read_text()[-2000:]
        assert {name: p.pid for name, p in procs.items()} == pids and all(p.poll() is None for p in procs.values()), \
            "every service ran throughout"
    finally:
        watch.close()
