"""The bus's own security (issue 25): a router process with TLS, mutual authentication and the access
control of common.access_control, certificates from `hairbot certs`. Only the trajectory service's
certificate can publish a preview; any certified process can stop the arm; another CA's
certificate, or none, cannot join at all; no process can hold another role's liveliness token."""

from __future__ import annotations

import os
import subprocess
import time

import numpy as np
import pytest

from common.access_control import acl_config, publishers
from common.bus import BusSettings, open_bus
from common.errors import ConfigError
from common.messages import Stop, TrajectoryPreview, trajectory_hash
from tests.conftest import REPO, free_port, hairbot, wait_port


def test_the_rules_follow_the_topic_table():
    assert publishers("arm/trajectory") == ("trajectory",)
    assert publishers("arm/decision") == ("ui_bridge", "client")
    assert set(publishers("arm/stop")) >= {"ui_bridge", "client", "app", "planner", "segmenter"}
    acl = acl_config("lab/jaco1")
    assert acl["default_permission"] == "deny"
    puts = {r["id"]: r["key_exprs"] for r in acl["rules"] if r["messages"] == ["put"]}
    assert set(puts["trajectory puts"]) == {"lab/jaco1/arm/trajectory", "lab/jaco1/path/region", "lab/jaco1/service/stats",
                                            "lab/jaco1/arm/stop"}
    assert "app puts" in puts and puts["app puts"] == ["lab/jaco1/arm/stop"]


def _preview(trajectory_id: str) -> TrajectoryPreview:
    q, poses = np.zeros((5, 6)), np.tile(np.eye(4), (2, 1, 1))
    return TrajectoryPreview(frame_stamp_ns=0, frame_seq=0, trajectory_id=trajectory_id, path_id="p", request_id="r", ok=True,
                             content_hash=trajectory_hash(trajectory_id, 0.01, q, poses), dt=0.01, q=q, comb_poses=poses,
                             duration_s=0.05, peak_joint_speed=np.zeros(6), peak_comb_speed=0.0)


@pytest.fixture(scope="module")
def secure_router(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("tls")
    certs, rogue = tmp / "certs", tmp / "rogue"
    for folder in (certs, rogue):
        made = subprocess.run(hairbot("certs", str(folder)), cwd=REPO, capture_output=True, text=True, timeout=60)
        assert made.returncode == 0, made.stderr
    port = free_port()
    endpoint = f"tls/127.0.0.1:{port}"
    env = dict(os.environ, HAIRBOT__BUS__CERTS_DIR=str(certs), HAIRBOT__ROUTER__LISTEN=f'["{endpoint}"]',
               HAIRBOT__BUS__CONNECT=f'["{endpoint}"]', HAIRBOT_LOG_DIR=str(tmp / "logs"))
    router = subprocess.Popen(hairbot("run", "router"), cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        wait_port(port)
        yield endpoint, certs, rogue
    finally:
        router.terminate()
        router.wait(10)


def _settings(endpoint, certs, identity, **kw) -> BusSettings:
    return BusSettings(connect=[endpoint], certs_dir=str(certs), identity=identity, connect_timeout_s=3.0, **kw)


def _received(inbox, seconds: float = 1.5) -> list:
    got, end = [], time.monotonic() + seconds
    while time.monotonic() < end:
        item = inbox.get(timeout=0.05)
        if item is not None:
            got.append(item)
    return got


@pytest.mark.timeout(120)
def test_only_the_right_roles_publish_and_strangers_cannot_join(secure_router):
    endpoint, certs, rogue = secure_router
    with open_bus(_settings(endpoint, certs, "app"), "watcher", alive=False) as watcher:
        inbox = watcher.inbox("arm/trajectory", "arm/stop")
        time.sleep(0.5)
        with open_bus(_settings(endpoint, certs, "trajectory"), "trajectory", alive=False) as real:
            real.publisher("arm/trajectory").put(_preview("real"))
            got = _received(inbox)
        assert [g.message.trajectory_id for g in got if g.topic == "arm/trajectory"] == ["real"]

        with open_bus(_settings(endpoint, certs, "planner"), "planner", alive=False) as other_role:
            other_role.publisher("arm/trajectory").put(_preview("forged"))  # the attack of issue 25, by a certified process
            other_role.publisher("arm/stop").put(Stop(reason="anyone may stop the arm", source="test"))
            got = _received(inbox)
        assert [g.topic for g in got] == ["arm/stop"], "the forged preview was dropped by the router, the stop was not"

        with pytest.raises(ConfigError, match="cannot join the bus"):
            with open_bus(_settings(endpoint, rogue, "trajectory"), "trajectory", alive=False):
                pass  # another authority's certificate: refused at the handshake
        with pytest.raises(ConfigError, match="cannot join the bus"):
            with open_bus(BusSettings(connect=[endpoint.replace("tls/", "tcp/")], certs_dir="", connect_timeout_s=3.0), "plain", alive=False):
                pass


@pytest.mark.timeout(120)
def test_no_process_passes_for_another_service(secure_router):
    endpoint, certs, _ = secure_router
    with open_bus(_settings(endpoint, certs, "app"), "watcher", alive=False) as watcher:
        with open_bus(_settings(endpoint, certs, "planner"), "arm_jaco"):  # the planner's certificate, the arm's name
            with open_bus(_settings(endpoint, certs, "ui_bridge"), "ui_bridge"):
                time.sleep(1.0)
                alive = watcher.alive_services(timeout=2.0)
    assert "ui_bridge" in alive and "arm_jaco" not in alive


def test_a_missing_certificate_and_a_plain_endpoint_are_clear_errors(tmp_path):
    with pytest.raises(ConfigError, match="hairbot certs"):
        with open_bus(BusSettings(connect=["tls/127.0.0.1:1"], certs_dir=str(tmp_path)), "planner", alive=False):
            pass
    with pytest.raises(ConfigError, match="tls/HOST:PORT"):
        with open_bus(BusSettings(connect=["tcp/127.0.0.1:1"], certs_dir=str(tmp_path)), "planner", alive=False):
            pass
    with pytest.raises(ConfigError, match="needs the certificates of"):  # TLS, but the certificates left out
        with open_bus(BusSettings(connect=["tls/127.0.0.1:1"], certs_dir=""), "planner", alive=False):
            pass
