"""`hairbot session` against the whole running system (`hairbot up` on the simulated default, on
TLS and access control): nothing runs without its accept, each stroke that runs is exactly the
preview shown, the session's pause and end work, and a STOP ends the session."""

from __future__ import annotations

import json
import subprocess
import threading
import time

import pytest

from common.bus import open_bus
from common.messages import ArmEvent, Decision, Stop, TrajectoryPreview
from tests.conftest import REPO, bus_env, free_port, hairbot, running_up, settings_of


@pytest.fixture(scope="module")
def system(tmp_path_factory, certs_dir):
    tmp = tmp_path_factory.mktemp("session")
    env = bus_env(free_port(), certs_dir, HAIRBOT_LOG_DIR=str(tmp / "logs"), HAIRBOT__UI_BRIDGE__PORT=str(free_port()),
                  HAIRBOT__UI_BRIDGE__SETTINGS_FILE=str(tmp / "ui_settings.json"))
    with running_up(["--no-install", "--set", "sim.motion=0"], env):
        with open_bus(settings_of(env), "session-test", alive=False) as bus:
            seen = Seen(bus)
            deadline = time.monotonic() + 90
            while not seen.neatness.is_set():  # the planner has a field: sessions can be answered
                assert time.monotonic() < deadline, "no hair/neatness from the planner"
                time.sleep(0.2)
            yield env, seen


class Seen:
    """Everything the test's own bus session sees of previews, decisions and arm events."""

    def __init__(self, bus):
        self.previews: dict[str, TrajectoryPreview] = {}
        self.decisions: list[Decision] = []
        self.events: list[ArmEvent] = []
        self.neatness = threading.Event()
        self.bus = bus
        bus.subscribe_raw(bus.key("arm/trajectory"), lambda s: self._preview(TrajectoryPreview.decode(s.payload.to_bytes())))
        bus.subscribe_raw(bus.key("arm/decision"), lambda s: self.decisions.append(Decision.decode(s.payload.to_bytes())))
        bus.subscribe_raw(bus.key("arm/event"), lambda s: self.events.append(ArmEvent.decode(s.payload.to_bytes())))
        bus.subscribe_raw(bus.key("hair/neatness"), lambda s: self.neatness.set())

    def _preview(self, preview: TrajectoryPreview) -> None:
        self.previews[preview.trajectory_id] = preview

    def started(self) -> list[str]:
        return [e.trajectory_id for e in self.events if e.event == "started"]


def session(env: dict, *args: str, stdin: str = "", timeout: float = 240) -> tuple[int, dict, str]:
    out = subprocess.run(hairbot("session", "--json", *args), cwd=REPO, env=env, input=stdin, capture_output=True,
                         text=True, timeout=timeout)
    text = out.stdout[out.stdout.index("{"):] if "{" in out.stdout else "{}"
    return out.returncode, json.loads(text), out.stdout + out.stderr


def test_skipped_strokes_never_move_the_arm(system):
    env, seen = system
    before = len(seen.events)
    code, report, out = session(env, "--max-strokes", "2", stdin="n\nn\nq\n")
    assert code == 0, out
    shown = [s for s in report["strokes"] if s.get("trajectory", {}).get("ok")]
    assert len(shown) == 3 and [s["outcome"]["outcome"] for s in shown] == ["skipped", "skipped", "ended"], out
    assert report["outcome"]["outcome"] == "ended"
    time.sleep(1.0)
    assert not [e for e in seen.events[before:] if e.event == "started"], "a stroke ran without its accept"


def test_enter_in_the_pause_pauses_the_session_and_nothing_runs(system):
    env, seen = system
    before = len(seen.events)
    code, report, out = session(env, "--accept-each", "--pause", "30", stdin="\nq\n", timeout=120)
    assert code == 0 and report["outcome"]["outcome"] == "ended", out
    time.sleep(1.0)
    assert not [e for e in seen.events[before:] if e.event == "started"]


def test_each_accepted_stroke_is_the_preview_shown_and_the_session_ends_by_itself(system):
    env, seen = system
    decisions_before, events_before = len(seen.decisions), len(seen.events)
    code, report, out = session(env, "--accept-each", "--pause", "0.2", "--max-strokes", "2", timeout=400)
    assert code == 0, out
    assert report["outcome"]["outcome"] == "ended" and "2 strokes done" in report["outcome"]["reason"], out
    done = [s for s in report["strokes"] if s["outcome"]["outcome"] == "done"]
    assert len(done) == 2
    time.sleep(1.0)
    decisions = seen.decisions[decisions_before:]
    assert [d.trajectory_id for d in decisions] == [s["trajectory"]["trajectory_id"] for s in done]
    for d in decisions:  # the accept names exactly the preview the trajectory service published
        assert d.accept and d.content_hash == seen.previews[d.trajectory_id].content_hash
    ran = [e.trajectory_id for e in seen.events[events_before:] if e.event == "done"]
    assert ran == [d.trajectory_id for d in decisions]
    assert report["state"]["strokes_done"] == 2 and report["state"]["combed"] > 0


def test_a_stop_from_another_app_ends_the_session(system):
    env, seen = system
    events_before = len(seen.events)
    proc = subprocess.Popen(hairbot("session", "--json", "--accept-each", "--pause", "0.2", "--max-strokes", "5"), cwd=REPO,
                            env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 300
        while not [e for e in seen.events[events_before:] if e.event == "started"]:
            assert time.monotonic() < deadline and proc.poll() is None, proc.stdout.read() if proc.poll() is not None else ""
            time.sleep(0.1)
        with open_bus(settings_of(env, identity="app"), "stopper", alive=False) as app:
            app.publisher("arm/stop").put(Stop(reason="an assistive app said stop", source="test app"))
        out, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    report = json.loads(out[out.index("{"):])
    assert proc.returncode == 1 and report["outcome"]["outcome"] == "stopped", out
    assert "an assistive app said stop" in report["outcome"]["reason"]
    started = [e.trajectory_id for e in seen.events[events_before:] if e.event == "started"]
    assert len(started) == 1, "no stroke after the stop"
