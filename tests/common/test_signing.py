"""Signed commands (common/signing.py): the receivers' own check of who sent a preview, a decision or
the user's settings, which holds where the router's access control does not (a router without its
rules, here a TLS router started with none)."""

from __future__ import annotations

import subprocess
import sys
import time
from dataclasses import replace

import numpy as np
import pytest

from common.bus import BusSettings, open_bus
from common.errors import ConfigError, MessageError
from common.messages import Decision, UserSettings
from common.signing import Signer, Verifier, signed_bytes
from tests.common.test_access_control import _preview
from tests.conftest import REPO, free_port, wait_port


def test_what_is_signed_covers_every_field_but_seq():
    preview = _preview("t1")
    base = signed_bytes(preview)
    assert signed_bytes(replace(preview, seq=7)) == base
    assert signed_bytes(replace(preview, stamp_ns=preview.stamp_ns + 1)) != base  # a signed message cannot be made younger
    bumped = preview.q.copy()
    bumped[2, 5] += 0.15
    assert signed_bytes(replace(preview, q=bumped)) != base
    assert signed_bytes(replace(preview, peak_joint_speed=np.ones(6))) != base


def test_only_the_topics_publishers_signatures_pass(certs_dir):
    verifier = Verifier(str(certs_dir))
    decision = Decision(trajectory_id="t1", content_hash="ab" * 32, accept=True)
    decision.signature = Signer(str(certs_dir), "client").sign(decision)
    assert verifier.signer_of(decision, ("ui_bridge", "client")) == "client"
    with pytest.raises(MessageError, match="not signed by trajectory"):
        verifier.signer_of(decision, ("trajectory",))
    with pytest.raises(MessageError, match="not signed by"):
        verifier.signer_of(replace(decision, trajectory_id="t2"), ("ui_bridge", "client"))  # altered after signing
    with pytest.raises(MessageError, match="not signed"):
        verifier.signer_of(replace(decision, signature=""), ("ui_bridge", "client"))


def test_a_certificate_of_another_authority_or_none_is_a_clear_error(tmp_path, certs_dir):
    from tools.certs import make_certificates

    make_certificates(tmp_path, [])
    (tmp_path / "ca.pem").write_bytes((certs_dir / "ca.pem").read_bytes())  # this robot's authority, another's role files
    with pytest.raises(ConfigError, match="not a certificate of this robot's authority"):
        Verifier(str(tmp_path)).preload(("trajectory",))
    (tmp_path / "ui_bridge.pem").unlink()
    with pytest.raises(ConfigError, match="copy that certificate"):
        Verifier(str(tmp_path)).preload(("ui_bridge",))


@pytest.fixture(scope="module")
def router_without_rules(certs_dir):
    """A TLS router with mutual authentication but no access control: every certified put goes through."""
    port = free_port()
    code = ("import threading, sys; from common.bus import BusSettings, zenoh_config; import zenoh; "
            f"s = zenoh.open(zenoh_config(BusSettings(certs_dir={str(certs_dir)!r}), mode='router', "
            f"listen=['tls/127.0.0.1:{port}'], connect=[])); threading.Event().wait()")
    router = subprocess.Popen([sys.executable, "-c", code], cwd=REPO, stderr=subprocess.DEVNULL)
    try:
        wait_port(port)
        yield f"tls/127.0.0.1:{port}"
    finally:
        router.kill()
        router.wait(5)


def _bus(endpoint: str, certs_dir, identity: str) -> BusSettings:
    return BusSettings(connect=[endpoint], certs_dir=str(certs_dir), identity=identity, connect_timeout_s=5.0)


def test_receivers_drop_commands_their_topics_publishers_did_not_sign(router_without_rules, certs_dir):
    with open_bus(_bus(router_without_rules, certs_dir, "arm_jaco"), "arm_jaco", alive=False) as arm:
        inbox = arm.inbox("arm/trajectory", "ui/settings")
        time.sleep(0.5)
        for role, trajectory_id in (("trajectory", "real"), ("app", "forged"), ("planner", "forged-too")):
            with open_bus(_bus(router_without_rules, certs_dir, role), role, alive=False) as sender:
                sender.publisher("arm/trajectory").put(_preview(trajectory_id))
                sender.publisher("ui/settings").put(UserSettings(force_limit_n=15.0))
                time.sleep(0.3)
        got = []
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline:
            item = inbox.get(timeout=0.1)
            if item is not None:
                got.append((item.topic, getattr(item.message, "trajectory_id", "")))
    assert got == [("arm/trajectory", "real")], "only the trajectory service's preview; the bridge sent no settings"
    assert arm.counters.dropped["arm/trajectory"] == 2 and arm.counters.dropped["ui/settings"] == 3
