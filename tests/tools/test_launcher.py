"""`hairbot up` as a user runs it: every service up, status lists them, Ctrl-C stops all within 5 s."""

from __future__ import annotations

import signal
import socket
import subprocess
import time

import psutil

from common.bus import open_bus
from services import SERVICES
from tests.conftest import REPO, hairbot, running_up, settings_of


def test_up_status_and_clean_stop(up_env):
    up = subprocess.Popen(hairbot("up"), cwd=REPO, env=up_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 120
        status = None
        while time.monotonic() < deadline:
            status = subprocess.run(hairbot("status"), cwd=REPO, env=up_env, capture_output=True, text=True, timeout=30)
            if status.returncode == 0:
                break
            assert up.poll() is None, up.stdout.read()
            time.sleep(1)
        assert status is not None and status.returncode == 0, status.stdout + status.stderr
        for name in SERVICES:
            assert f"{name}" in status.stdout and "down" not in status.stdout
        time.sleep(2.0)  # the launcher's own liveliness view refreshes every 0.5 s
        children = psutil.Process(up.pid).children(recursive=True)
        assert len(children) >= len(SERVICES) + 1  # the services and the router
        t = time.monotonic()
        up.send_signal(signal.SIGINT)
        out, _ = up.communicate(timeout=10)
        assert time.monotonic() - t < 5.0
        assert up.returncode == 0, out
        assert "all 6 services up" in out
        assert not [c for c in children if c.is_running() and c.status() != psutil.STATUS_ZOMBIE]
    finally:
        if up.poll() is None:
            up.kill()


def test_up_fails_with_the_reason_when_a_service_cannot_start(up_env):
    out = subprocess.run(hairbot("up", "--set", "planner.no_such_setting=1"), cwd=REPO, env=up_env,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 1
    assert "planner failed to start" in out.stderr
    assert "unknown key(s) no_such_setting" in out.stderr


def test_up_rejects_an_unknown_config_section(up_env):
    out = subprocess.run(hairbot("up", "--set", "segmentr.alpha=0.5"), cwd=REPO, env=up_env,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 1 and "unknown config section(s) segmentr" in out.stderr


def test_a_crashed_service_is_started_again_and_shown(up_env):
    """Issue 25: a kill -9 of a service left the system unable to comb until someone restarted it."""
    with running_up(["--services", "planner,trajectory"], up_env) as (up, lines):
        planner = next(c for c in psutil.Process(up.pid).children(recursive=True) if "planner" in " ".join(c.cmdline()))
        planner.kill()
        killed = time.monotonic()
        while not any("planner started again" in line for line in lines):
            assert time.monotonic() - killed < 30, "".join(lines)
            time.sleep(0.2)
        with open_bus(settings_of(up_env), "test", alive=False) as bus:
            while "planner" not in bus.alive_services(timeout=1.0):
                assert time.monotonic() - killed < 60, "".join(lines)
        assert any("planner exited" in line for line in lines)


def test_up_refuses_a_port_another_program_listens_on(up_env):
    """Issue 25: with another process on the router's port, the services joined whatever listened there."""
    endpoint = up_env["HAIRBOT__BUS__CONNECT"].strip('[]"')
    port = int(endpoint.rsplit(":", 1)[1])
    with socket.socket() as squatter:
        squatter.bind(("127.0.0.1", port))
        squatter.listen()
        t = time.monotonic()
        out = subprocess.run(hairbot("up", "--services", "planner"), cwd=REPO, env=up_env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 1 and "already listens" in out.stderr, out.stderr
    assert time.monotonic() - t < 20
