"""Real Zenoh sessions in real processes over loopback, through a real router."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import msgpack
import pytest

from common.bus import open_bus
from common.messages import PathRequest, ServiceStats
from common.runtime import inputs_of
from services import SERVICES
from tests.conftest import REPO, hairbot, settings_of

from .samples import samples


def _wait(predicate, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


def test_two_processes_exchange_messages(router_env, bus_settings):
    endpoint = bus_settings.connect[0]
    child = subprocess.Popen([sys.executable, str(REPO / "tests/common/echo_service.py"), endpoint], cwd=REPO,
                             env=router_env)
    try:
        with open_bus(bus_settings, "test", alive=False) as bus:
            _wait(lambda: "echo" in bus.alive_services(), 20, "the echo service's liveliness token")
            inbox = bus.inbox("path/candidate")
            time.sleep(0.3)
            pub = bus.publisher("path/request")
            for i in range(20):
                pub.put(PathRequest(request_id=f"r{i}", x=float(i), y=2.0 * i))
            got = []
            deadline = time.monotonic() + 10
            while len(got) < 20 and time.monotonic() < deadline:
                r = inbox.get(timeout=0.5)
                if r:
                    got.append(r.message)
        assert [c.request_id for c in got] == [f"r{i}" for i in range(20)], "commands arrive reliably and in order"
        assert [c.seq for c in got] == list(range(20))
        assert got[5].points[0].tolist() == [5.0, 10.0]
    finally:
        child.terminate()
        child.wait(5)


def _garbage(topic: str) -> list[bytes]:
    valid = msgpack.unpackb(samples()[topic].encode())
    wrong_type = dict(valid, seq="seven")
    return [b"\xc1\xff garbage", msgpack.packb([1, 2, 3]), msgpack.packb(wrong_type, use_bin_type=True),
            samples()[topic].encode()[:-5], msgpack.packb(dict(valid, v=999), use_bin_type=True)]


@pytest.mark.parametrize("service", SERVICES)
def test_service_survives_garbage_on_each_input(router_env, bus_settings, service):
    proc = subprocess.Popen(hairbot("run", service), cwd=REPO, env=router_env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        with open_bus(bus_settings, "garbage-test", alive=False) as bus:
            _wait(lambda: service in bus.alive_services(), 60, f"{service} to come up")
            stats = bus.inbox("service/stats")
            sent = {}
            for topic in inputs_of(service):
                pub = bus.raw_publisher(topic)
                # Up (liveliness) comes before a service has built its world or loaded its network
                # and subscribed: wait for its subscription, the only one on this router.
                _wait(lambda: pub.matching_status.matching, 60, f"{service} to subscribe to {topic}")
                for payload in _garbage(topic):
                    pub.put(payload)
                    time.sleep(0.02)  # latest-only topics keep one message: give the service time to take each
                sent[topic] = len(_garbage(topic))

            def dropped_all():
                r = stats.get(timeout=0.5)
                if r and isinstance(r.message, ServiceStats) and r.message.service == service:
                    return all(r.message.dropped.get(t, 0) >= 1 for t in sent) and r.message
                return None

            last = _wait(dropped_all, 15, f"{service} to report the dropped messages")
            assert proc.poll() is None, "the service must keep running"
            assert service in bus.alive_services()
            assert set(last.dropped) <= set(sent), "only garbage was dropped"
    finally:
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=10)
    assert proc.returncode == 0, out
    assert "dropped malformed message" in out


def test_sigterm_stops_a_service_within_2_s(router_env, bus_settings):
    proc = subprocess.Popen(hairbot("run", "planner"), cwd=REPO, env=router_env, stderr=subprocess.PIPE, text=True)
    with open_bus(bus_settings, "t", alive=False) as bus:
        _wait(lambda: "planner" in bus.alive_services(), 60, "planner")
        t = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        proc.wait(5)
        assert time.monotonic() - t < 2.0
        assert proc.returncode == 0
        _wait(lambda: "planner" not in bus.alive_services(), 3, "the token to go away")


def test_missing_router_gives_a_clear_error(certs_dir):
    env = dict(os.environ, HAIRBOT__BUS__CONNECT='["tls/127.0.0.1:9"]', HAIRBOT__BUS__CERTS_DIR=str(certs_dir),
               HAIRBOT__BUS__CONNECT_TIMEOUT_S="0")
    out = subprocess.run(hairbot("run", "planner"), cwd=REPO, env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 1
    assert "cannot join the bus at tls/127.0.0.1:9" in out.stderr and "hairbot up" in out.stderr


def test_outside_program_stop_decodes_as_a_valid_stop(tls_router_env):
    """examples/emergency_stop.py uses only zenoh + msgpack and the documented schema, on the default
    bus (TLS, as the `app` role)."""
    env = dict(tls_router_env, HAIRBOT_ROUTER=json.loads(tls_router_env["HAIRBOT__BUS__CONNECT"])[0],
               HAIRBOT_CERTS=tls_router_env["HAIRBOT__BUS__CERTS_DIR"])
    with open_bus(settings_of(tls_router_env), "t", alive=False) as bus:
        inbox = bus.inbox("arm/stop")
        time.sleep(0.3)
        out = subprocess.run([sys.executable, str(REPO / "examples/emergency_stop.py"), "test", "reason"], env=env,
                             capture_output=True, text=True, timeout=30)
        assert out.returncode == 0, out.stderr
        got = inbox.get(timeout=5)
    assert got is not None and got.message.reason == "test reason" and bus.counters.dropped["arm/stop"] == 0
