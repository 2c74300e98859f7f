"""The arm_jaco service as a real process on a real router: accepts, stops, watchdog, `hairbot stroke`."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading
import time

import msgpack
import numpy as np
import pytest

from common.bus import open_bus
from common.jaco import model as jm
from common.messages import Decision, Heartbeat, PathCandidate
from tests.conftest import REPO, hairbot

from .conftest import ArmWatch, crafted, slow_move


def beat_until(bus, trajectory_id: str, stop: threading.Event) -> threading.Thread:
    def run():
        pub = bus.publisher("ui/heartbeat")
        while not stop.is_set():
            pub.put(Heartbeat(source="test", trajectory_id=trajectory_id))
            stop.wait(0.1)

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    return thread


@pytest.fixture(scope="module")
def arm(router_env):
    proc = subprocess.Popen(hairbot("run", "arm_jaco"), cwd=REPO, env=router_env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    yield proc
    proc.send_signal(signal.SIGTERM)
    out, _ = proc.communicate(timeout=10)
    assert proc.returncode == 0, out


@pytest.fixture
def bus(arm, bus_settings):
    with open_bus(bus_settings, "test", alive=False) as b:
        watch = ArmWatch(b)
        watch.latest(60.0)  # the service is up and publishing
        yield b, watch


def accept(b, preview, **overrides):
    decision = {"trajectory_id": preview.trajectory_id, "content_hash": preview.content_hash, "accept": True, "source": "test"}
    b.publisher("arm/decision").put(Decision(**{**decision, **overrides}))


def test_only_the_exact_accept_of_a_valid_trajectory_moves_the_arm(bus):
    b, watch = bus
    q0 = watch.latest().q
    previews = b.publisher("arm/trajectory")
    good, too_fast = slow_move(q0), crafted(slow_move(q0).q[::4])
    previews.put(good)
    previews.put(too_fast)
    time.sleep(0.2)
    accept(b, good, content_hash="0" * 64)
    accept(b, too_fast)
    accept(b, good, trajectory_id="nobody")
    assert "content hash does not match" in watch.event(good.trajectory_id, ("rejected", "started")).reason
    assert "over the 0.120 m/s limit" in watch.event(too_fast.trajectory_id, ("rejected", "started")).reason  # HOME is away from the head: the transit speed
    assert watch.event("nobody", ("rejected",)).reason.startswith("no preview 'nobody'")
    assert np.array_equal(watch.latest().q, q0) and watch.latest().status in ("idle", "stopped")
    done = threading.Event()
    beat_until(b, good.trajectory_id, done)
    mark = len(watch.events)
    accept(b, good)
    try:
        assert watch.event(good.trajectory_id, ("started", "rejected"), since=mark).event == "started"
        assert watch.event(good.trajectory_id, ("done", "stopped"), timeout=good.duration_s + 10).event == "done"
    finally:
        done.set()
    time.sleep(0.05)
    assert np.allclose(watch.latest().q, good.q[-1], atol=1e-9)


def test_a_bare_stop_envelope_halts_the_arm_within_a_cycle_or_two(bus):
    b, watch = bus
    preview = slow_move(watch.latest().q)
    b.publisher("arm/trajectory").put(preview)
    time.sleep(0.2)
    done = threading.Event()
    beat_until(b, preview.trajectory_id, done)
    try:
        accept(b, preview)
        watch.event(preview.trajectory_id, ("started",))
        time.sleep(0.6)
        sent_ns = time.time_ns()
        b.raw_publisher("arm/stop").put(msgpack.packb({"v": 1, "stamp_ns": sent_ns, "seq": 0}))  # the envelope alone
        stopping = watch.first(lambda s: s.status == "stopping", sent_ns)
        still = watch.first(lambda s: not np.any(s.dq), sent_ns)
        event = watch.event(preview.trajectory_id, ("stopped", "done"))
    finally:
        done.set()
    # 10 ms cycles; a loaded 2-core test machine gets generous slack (bench.py measures it).
    assert (stopping.stamp_ns - sent_ns) / 1e9 < 0.1
    assert 0 < (still.stamp_ns - stopping.stamp_ns) / 1e9 < 0.5, "the ramp at the acceleration limits"
    assert event.event == "stopped" and event.reason == "stop from an unnamed sender"


def test_heartbeat_silence_stops_the_arm(bus):
    b, watch = bus
    preview = slow_move(watch.latest().q)
    b.publisher("arm/trajectory").put(preview)
    time.sleep(0.2)
    done = threading.Event()
    beater = beat_until(b, preview.trajectory_id, done)
    accept(b, preview)
    watch.event(preview.trajectory_id, ("started",))
    time.sleep(0.4)
    done.set()
    beater.join()
    last_ns = time.time_ns()  # the last beat went out at most now
    stopping = watch.first(lambda s: s.status == "stopping", last_ns)
    event = watch.event(preview.trajectory_id, ("stopped", "done"))
    assert event.event == "stopped" and event.reason.startswith("no heartbeat for 0.5")
    assert 0.4 < (stopping.stamp_ns - last_ns) / 1e9 < 0.7


class FakePlannerAndTrajectory:
    """Stands in for planner + trajectory: answers path/request, previews a slow move per candidate."""

    def __init__(self, bus_settings):
        self.stop = threading.Event()
        self.previews = []
        self.thread = threading.Thread(target=self._run, args=(bus_settings,), daemon=True)
        self.thread.start()

    def _run(self, bus_settings):
        with open_bus(bus_settings, "fake", alive=False) as b:
            inbox = b.inbox("path/request", "arm/state")
            b.serve_queries("path/request", inbox)
            candidates, previews = b.publisher("path/candidate"), b.publisher("arm/trajectory")
            q = None
            while not self.stop.is_set():
                got = inbox.get(timeout=0.05)
                if got is None:
                    continue
                if got.topic == "arm/state":
                    q = got.message.q
                    continue
                r = got.message
                c = PathCandidate(frame_stamp_ns=0, frame_seq=0, request_id=r.request_id, path_id=f"path-{r.request_id}",
                                  ok=True, method=r.method, points=np.array([[r.x, r.y], [r.x + 5, r.y + 40]], np.float32),
                                  stop_reason="left the hair", compute_ms=1.0)
                candidates.put(c)
                if got.query is not None:
                    b.reply(got.query, c)
                # back and forth about HOME: turning one way each time swings the comb round to the face
                q_from = jm.HOME_Q if q is None else q
                preview = slow_move(q_from, -0.2 if q_from[0] >= jm.HOME_Q[0] - 1e-6 else 0.2)
                preview.path_id, preview.request_id = c.path_id, c.request_id
                self.previews.append(preview)
                previews.put(preview)

    def close(self):
        self.stop.set()
        self.thread.join(5)


def stroke(router_env, *args, **kw):
    """`hairbot stroke ARGS` as a process (python -m, until tools/cli.py registers the command)."""
    return subprocess.Popen([sys.executable, "-m", "tools.stroke_client", *args], cwd=REPO, env=router_env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def test_hairbot_stroke_previews_then_runs_exactly_that_trajectory(bus, bus_settings, router_env):
    _, watch = bus
    fake = FakePlannerAndTrajectory(bus_settings)
    try:
        q0 = watch.latest().q
        out, err = stroke(router_env, "--start", "320,100", "--method", "straight").communicate(timeout=60)
        assert "path path-" in out and "(straight, 2 points)" in out and "trajectory " in out, out + err
        assert "previewed" in out and np.array_equal(watch.latest().q, q0), "no --accept: nothing moves"
        proc = stroke(router_env, "--start", "320,100", "--accept", "--json")
        out, err = proc.communicate(timeout=60)
        report = json.loads(out)
        assert proc.returncode == 0, out + err
        assert report["outcome"]["outcome"] == "done" and report["outcome"]["completed"]
        ran = fake.previews[-1]
        assert report["trajectory"]["trajectory_id"] == ran.trajectory_id
        assert report["trajectory"]["content_hash"] == ran.content_hash and report["path"]["points"][0] == [320.0, 100.0]
        assert watch.event(ran.trajectory_id, ("done",)).event == "done"
        time.sleep(0.05)
        assert np.allclose(watch.latest().q, ran.q[-1], atol=1e-9)
    finally:
        fake.close()


def test_ctrl_c_in_hairbot_stroke_stops_the_arm(bus, bus_settings, router_env):
    _, watch = bus
    fake = FakePlannerAndTrajectory(bus_settings)
    try:
        proc = stroke(router_env, "--start", "300,120", "--accept")
        deadline = time.monotonic() + 30
        while not (fake.previews and any(e.event == "started" and e.trajectory_id == fake.previews[-1].trajectory_id
                                         for e in list(watch.events))):
            assert time.monotonic() < deadline and proc.poll() is None, proc.communicate()
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=20)
        event = watch.event(fake.previews[-1].trajectory_id, ("stopped", "done"))
    finally:
        fake.close()
    assert proc.returncode == 130, out + err
    assert event.event == "stopped" and event.reason == "stop from hairbot stroke: Ctrl-C in hairbot stroke"
    assert "interrupted" in out


def test_a_force_limit_above_the_hard_cap_is_refused_at_start(router_env):
    env = dict(router_env, HAIRBOT__ARM_JACO__FORCE_LIMIT_N="20")
    out = subprocess.run(hairbot("run", "arm_jaco"), cwd=REPO, env=env, capture_output=True, text=True, timeout=60, check=False)
    assert out.returncode == 2 and "force_limit_n = 20" in out.stderr and "15.0" in out.stderr, out.stderr
