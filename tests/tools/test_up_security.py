"""Issue 25's attacks against `hairbot up` as a user starts it, with no security settings at all (a
fresh machine: HOME is empty). On its first start it makes the machine's certificates; the router
then refuses a stranger, and drops what a certified outside program sends that would move the arm
or change its settings. The same messages sent with the right roles' certificates do move it: the
attacks fail because of the access control, not because the forged messages were malformed."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pytest
import zenoh

from common.bus import open_bus
from common.jaco import model as jm
from common.messages import Decision, Heartbeat, Stop, UserSettings
from tests.conftest import free_port, running_up, settings_of
from tests.services.arm_jaco.conftest import ArmWatch, slow_move


@pytest.fixture(scope="module")
def system(tmp_path_factory):
    home = tmp_path_factory.mktemp("home")
    endpoint = f'["tls/127.0.0.1:{free_port()}"]'  # the default scheme, on a port of the test's own
    env = {k: v for k, v in os.environ.items() if not k.startswith("HAIRBOT_")}
    env.update(HOME=str(home), HAIRBOT__BUS__CONNECT=endpoint, HAIRBOT__ROUTER__LISTEN=endpoint, PYTHONUNBUFFERED="1",
               HAIRBOT_LOG_DIR=str(home / "logs"))
    with running_up(["--no-install", "--services", "arm_jaco", "--set", "sim.motion=0"], env) as (_, lines):
        env["HAIRBOT__BUS__CERTS_DIR"] = str(home / ".local/state/hairbot/certs")  # for settings_of: where up made them
        yield env, lines


def _started(watch: ArmWatch, trajectory_id: str, within_s: float) -> bool:
    try:
        watch.event(trajectory_id, ("started",), timeout=within_s)
        return True
    except AssertionError:
        return False


def _attack(env: dict, preview_role: str, accept_role: str, settings_role: str, watch: ArmWatch) -> tuple[bool, float]:
    """A valid preview from HOME, its accept, 10 Hz heartbeats and 20 Hz settings (force limit 15 N),
    each sent with a role's certificate: whether the arm started it, and the force limit it applies after."""
    preview = slow_move(jm.HOME_Q, -0.05)
    with open_bus(settings_of(env, identity=preview_role), "attacker", alive=False) as p, \
            open_bus(settings_of(env, identity=accept_role), "attacker", alive=False) as a, \
            open_bus(settings_of(env, identity=settings_role), "attacker", alive=False) as s:
        p.publisher("arm/trajectory").put(preview)
        time.sleep(0.3)
        beats, settings = a.publisher("ui/heartbeat"), s.publisher("ui/settings")
        beats.put(Heartbeat(source="attacker", trajectory_id=preview.trajectory_id))
        a.publisher("arm/decision").put(Decision(trajectory_id=preview.trajectory_id, content_hash=preview.content_hash,
                                                 accept=True, source="attacker"))
        for _ in range(30):
            beats.put(Heartbeat(source="attacker", trajectory_id=preview.trajectory_id))
            settings.put(UserSettings(force_limit_n=15.0, comb_speed_m_s=0.15))
            time.sleep(0.05)
        started = _started(watch, preview.trajectory_id, 1.0)
        a.publisher("arm/stop").put(Stop(reason="end of the attack", source="attacker"))
    time.sleep(1.0)
    return started, watch.latest().force_limit_n


def test_up_makes_the_machines_certificates_on_its_first_start(system):
    env, lines = system
    assert any("made this machine's bus certificates" in line for line in lines), "".join(lines)
    assert (Path(env["HAIRBOT__BUS__CERTS_DIR"]) / "app.pem").is_file()
    assert any("router on tls/" in line for line in lines)


def test_a_process_without_a_certificate_cannot_join(system):
    env, _ = system
    endpoint = json.loads(env["HAIRBOT__BUS__CONNECT"])[0]
    for plain in (endpoint.replace("tls/", "tcp/"), endpoint):  # plain TCP; TLS trusting nothing, presenting nothing
        conf = zenoh.Config()
        conf.insert_json5("mode", '"client"')
        conf.insert_json5("connect/endpoints", json.dumps([plain]))
        conf.insert_json5("connect/timeout_ms", "3000")
        conf.insert_json5("scouting/multicast/enabled", "false")
        with pytest.raises(zenoh.ZError):
            zenoh.open(conf).close()


def test_an_outside_program_cannot_move_the_arm_or_change_its_settings(system):
    env, _ = system
    with open_bus(settings_of(env), "watch", alive=False) as bus:
        watch = ArmWatch(bus)
        assert watch.latest().force_limit_n == 5.0
        started, force_limit = _attack(env, "app", "app", "app", watch)
        assert not started and force_limit == 5.0  # the router dropped all of it
        started, force_limit = _attack(env, "trajectory", "client", "ui_bridge", watch)  # the roles that own those keys
        assert started and force_limit == 15.0
