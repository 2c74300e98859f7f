"""Shared fixtures: a real Zenoh router process on a free loopback port, and helpers to run services."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import threading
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


@pytest.fixture(scope="session")
def certs_dir(tmp_path_factory) -> Path:
    """One certificate authority for the test session, as `hairbot up` makes for a machine (TLS,
    mutual authentication and access control: the system's default)."""
    from tools.certs import make_certificates

    folder = tmp_path_factory.mktemp("certs")
    make_certificates(folder, [])
    return folder


def bus_env(port: int, certs: Path | None, **extra: str) -> dict:
    """Env for processes on a router at 127.0.0.1:`port`: with `certs`, TLS and access control as
    `hairbot up` runs by default; without, the plain bus (certs_dir empty, tcp/ endpoints)."""
    endpoint = f'["{"tls" if certs else "tcp"}/127.0.0.1:{port}"]'
    return dict(os.environ, HAIRBOT__BUS__CONNECT=endpoint, HAIRBOT__ROUTER__LISTEN=endpoint,
                HAIRBOT__BUS__CERTS_DIR=str(certs or ""), PYTHONUNBUFFERED="1", **extra)


def settings_of(env: dict, **kw):
    """The BusSettings of a test process on `env`'s router (its endpoint and certificates); with
    certificates, `identity` names the role whose messages it sends (the router drops the rest)."""
    from common.bus import BusSettings

    return BusSettings(connect=json.loads(env["HAIRBOT__BUS__CONNECT"]), certs_dir=env["HAIRBOT__BUS__CERTS_DIR"], **kw)


def _router(env: dict, port: int):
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


@pytest.fixture(scope="module")
def router_env(tmp_path_factory):
    """Env for child processes joining a fresh router: HAIRBOT__BUS__CONNECT / __ROUTER__LISTEN set.
    The plain bus: these tests send what several roles would (a trajectory and its accept), to test
    the services' logic; tests/common/test_access_control.py and tests on `hairbot up` test the rules."""
    port = free_port()
    yield from _router(bus_env(port, None, HAIRBOT_LOG_DIR=str(tmp_path_factory.mktemp("logs"))), port)


@pytest.fixture(scope="module")
def tls_router_env(tmp_path_factory, certs_dir):
    """The same on the default bus: TLS with mutual authentication, the router's access control."""
    port = free_port()
    yield from _router(bus_env(port, certs_dir, HAIRBOT_LOG_DIR=str(tmp_path_factory.mktemp("logs"))), port)


@pytest.fixture
def bus_settings(router_env):
    return settings_of(router_env)


@pytest.fixture
def up_env(tmp_path, certs_dir):
    """Env for `hairbot up` with its own router port and log folder, on TLS and access control (its default)."""
    return bus_env(free_port(), certs_dir, HAIRBOT_LOG_DIR=str(tmp_path / "logs"), HAIRBOT__UI_BRIDGE__PORT=str(free_port()),
                   HAIRBOT__UI_BRIDGE__SETTINGS_FILE=str(tmp_path / "ui_settings.json"))


@contextlib.contextmanager
def running_up(args: list[str], env: dict, timeout_s: float = 120.0):
    """`hairbot up ARGS` until all its services are up; yields (the process, its output lines, still
    growing); Ctrl-C (SIGINT) at the end."""
    up = subprocess.Popen(hairbot("up", *args), cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    threading.Thread(target=lambda: lines.extend(iter(up.stdout.readline, "")), daemon=True).start()
    try:
        deadline = time.monotonic() + timeout_s
        while not any("services up after" in line for line in lines):
            assert up.poll() is None and time.monotonic() < deadline, "".join(lines)
            time.sleep(0.2)
        yield up, lines
    finally:
        up.send_signal(signal.SIGINT)
        try:
            up.wait(15)
        except subprocess.TimeoutExpired:
            up.kill()
