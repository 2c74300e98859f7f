"""`hairbot up` as a user runs it: every service up, status lists them, Ctrl-C stops all within 5 s."""

from __future__ import annotations

import signal
import subprocess
import time

import psutil

from services import SERVICES
from tests.conftest import REPO, hairbot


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
