"""Issue 25: with its router gone, `hairbot stroke` waited 37 s before giving up; a client that loses
the router now says so at once, and the stroke ends there."""

from __future__ import annotations

import json
import subprocess
import sys
import time

from tests.conftest import REPO, bus_env, free_port, hairbot, wait_port

# Holds every path/request query unanswered, as a planner that hangs would.
MUTE_PLANNER = """
import sys, threading, zenoh
from common.bus import BusSettings, zenoh_config
session = zenoh.open(zenoh_config(BusSettings(connect=[sys.argv[1]], certs_dir=sys.argv[2]), identity="planner"))
held = []
queryable = session.declare_queryable("path/request", held.append)
threading.Event().wait()
"""


def test_hairbot_stroke_says_at_once_that_it_lost_the_router(certs_dir):
    port = free_port()
    env = bus_env(port, certs_dir)
    endpoint = json.loads(env["HAIRBOT__BUS__CONNECT"])[0]
    router = subprocess.Popen(hairbot("run", "router"), cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    mute = None
    try:
        wait_port(port)
        mute = subprocess.Popen([sys.executable, "-c", MUTE_PLANNER, endpoint, str(certs_dir)], cwd=REPO)
        time.sleep(2.0)
        stroke = subprocess.Popen(hairbot("stroke", "--start", "320,100", "--timeout", "60"), cwd=REPO, env=env,
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        time.sleep(4.0)  # its path request is waiting on the mute planner
        assert stroke.poll() is None
        router.kill()
        killed = time.monotonic()
        out, _ = stroke.communicate(timeout=30)
        assert time.monotonic() - killed < 3.0, out
        assert stroke.returncode == 1 and "lost the router" in out, out
    finally:
        for proc in (router, mute):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait(5)
