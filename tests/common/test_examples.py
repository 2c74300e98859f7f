"""The examples/ programs work against a real router on the default bus (TLS, access control, the
`app` certificate), using only zenoh and msgpack."""

from __future__ import annotations

import json
import subprocess
import sys
import time

from common.bus import open_bus
from tests.common.samples import samples
from tests.conftest import REPO, settings_of


def _example(name: str, env: dict) -> subprocess.Popen:
    env = dict(env, HAIRBOT_ROUTER=json.loads(env["HAIRBOT__BUS__CONNECT"])[0], HAIRBOT_CERTS=env["HAIRBOT__BUS__CERTS_DIR"])
    return subprocess.Popen([sys.executable, str(REPO / "examples" / name)], env=env, stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _publish_to(proc: subprocess.Popen, env: dict, role: str, topic: str, message, times: int = 1) -> None:
    with open_bus(settings_of(env, identity=role), "test", alive=False) as bus:
        pub = bus.publisher(topic)
        deadline = time.monotonic() + 20
        while not pub.has_subscribers() and time.monotonic() < deadline:
            time.sleep(0.05)
        for _ in range(times):
            pub.put(message)
            time.sleep(0.1)
        time.sleep(0.2)


def test_hair_mask_subscriber_prints_each_mask(tls_router_env):
    proc = _example("hair_mask_subscriber.py", tls_router_env)
    mask = samples()["hair/mask"]
    _publish_to(proc, tls_router_env, "segmenter", "hair/mask", mask, times=3)
    out, err = proc.communicate("\n", timeout=20)
    assert proc.returncode == 0, err
    assert f"frame {mask.frame_seq}: {mask.mask.mean():.1%} hair, {mask.face.mean():.1%} face, plane normal [ 0.  0. -1.]" in out


def test_arm_state_watcher_prints_status(tls_router_env):
    proc = _example("watch_arm.py", tls_router_env)
    _publish_to(proc, tls_router_env, "arm_jaco", "arm/state", samples()["arm/state"])
    out, err = proc.communicate("\n", timeout=20)
    assert proc.returncode == 0, err
    assert "moving    force  1.50 N  trajectory t1" in out
