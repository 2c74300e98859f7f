"""Shared fixtures: a real Zenoh router process on a free loopback port, and helpers to run services."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_port(port: int, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.05)
    raise TimeoutError(f"nothing listening on 127.0.0.1:{port}")


def hairbot(*args: str) -> list[str]:
    return [sys.executable, "-m", "tools.cli", *args]


@pytest.fixture(scope="module")
def router_env(tmp_path_factory):
    """Env for child processes joining a fresh router: HAIRBOT__BUS__CONNECT / __ROUTER__LISTEN set."""
    port = free_port()
    endpoint = f'["tcp/127.0.0.1:{port}"]'
    env = dict(os.environ, HAIRBOT__BUS__CONNECT=endpoint, HAIRBOT__ROUTER__LISTEN=endpoint, PYTHONUNBUFFERED="1",
               HAIRBOT_LOG_DIR=str(tmp_path_factory.mktemp("logs")))
    proc = subprocess.Popen(hairbot("run", "router"), env=env, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        wait_port(port)
        env["HAIRBOT_TEST_PORT"] = str(port)
        yield env
    finally:
        proc.terminate()
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@pytest.fixture
def bus_settings(router_env):
    from common.bus import BusSettings

    return BusSettings(connect=[f"tcp/127.0.0.1:{router_env['HAIRBOT_TEST_PORT']}"])


@pytest.fixture
def up_env(tmp_path):
    """Env for `hairbot up` with its own router port and log folder."""
    endpoint = f'["tcp/127.0.0.1:{free_port()}"]'
    return dict(os.environ, HAIRBOT__BUS__CONNECT=endpoint, HAIRBOT__ROUTER__LISTEN=endpoint, PYTHONUNBUFFERED="1",
                HAIRBOT_LOG_DIR=str(tmp_path / "logs"), HAIRBOT__UI_BRIDGE__PORT=str(free_port()),
                HAIRBOT__UI_BRIDGE__SETTINGS_FILE=str(tmp_path / "ui_settings.json"))
