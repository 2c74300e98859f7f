"""`hairbot bench arm`: how fast the simulated arm stops, through real processes on a real router.

Starts a Zenoh router and arm_jaco (sim backend, a still head: `sim.motion = 0`, so every press
meets the scalp where planned) as processes, and from this process measures, by message stamps
(one machine, one clock):
- stop: `arm/stop` sent -> the first `arm/state` with status "stopping" (reaction) and the first
  with zero joint velocity (at rest), during a slow joint move at the comb speed limit;
- force limit: the first `arm/state` reporting a force over the 5 N limit -> the first back under
  it, as the comb gives way, while it is pressed into the simulated head (`bench_strokes.press`,
  force yield off), with the peak force from the trip until the arm is at rest;
- watchdog: the last `ui/heartbeat` sent -> the first `arm/state` with status "stopping"
  (0.5 s of silence is the rule; the rest is the driver's reaction).
Each as p50 / p95 over `2 x --seconds` runs (10 by default).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import threading
import time

import numpy as np

from benchmarks import arm_strokes as bench_strokes
from benchmarks.cli import free_port
from common.bus import Bus, BusSettings, open_bus
from common.jaco import model as jm
from common.jaco.safety_settings import SafetySettings
from common.messages import (
    ArmEvent,
    ArmState,
    Decision,
    Heartbeat,
    Stop,
    TrajectoryPreview,
)
from sim_world.head import Head, HeadParams

TOOL = jm.comb_tool()
# The presses go 5 mm past the scalp on purpose, which the skull keep-out refuses, and the joint
# moves start wherever the last press left the comb, beside the head, where a turn of joint 1 can
# sweep it over the face: the skull and face keep-outs are off here and in the arm_jaco process
# this benchmark starts (it measures the driver's stops, not where strokes may go).
LIMITS = SafetySettings(skull_keep_out=False, face_keep_out=False).limits(0.05)
# Waits get a random part: a whole number of 10 ms cycles after the start event would send every
# stop at the same phase of the control loop and measure only one case.
_PHASE = np.random.default_rng(7)


class _Recorder:
    """Every arm/state and arm/event, as they arrive (decoding only: no work in the Zenoh thread)."""

    def __init__(self, bus: Bus) -> None:
        self.states: list[ArmState] = []
        self.events: list[ArmEvent] = []
        bus.subscribe_raw(bus.key("arm/state"), lambda s: self.states.append(ArmState.decode(s.payload.to_bytes())))
        bus.subscribe_raw(bus.key("arm/event"), lambda s: self.events.append(ArmEvent.decode(s.payload.to_bytes())))

    def wait(self, predicate, what: str, timeout_s: float = 30.0):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            found = predicate()
            if found is not None:
                return found
            time.sleep(0.01)
        raise TimeoutError(f"bench arm: no {what} within {timeout_s:.0f} s")

    def first_state(self, predicate, after_ns: int, what: str) -> ArmState:
        return self.wait(lambda: next((s for s in list(self.states) if s.stamp_ns >= after_ns and predicate(s)), None), what)

    def end_of(self, trajectory_id: str, timeout_s: float) -> ArmEvent:
        ends = ("done", "stopped", "rejected", "fault")
        return self.wait(lambda: next((e for e in list(self.events) if e.trajectory_id == trajectory_id and e.event in ends),
                                      None), f"end of {trajectory_id}", timeout_s)


class _Heartbeats:
    """ui/heartbeat at 10 Hz for one trajectory until stopped; remembers the last one's stamp."""

    def __init__(self, bus: Bus, trajectory_id: str) -> None:
        self.last_ns, self._done = 0, threading.Event()
        self._pub, self._id = bus.publisher("ui/heartbeat"), trajectory_id
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._done.is_set():
            beat = Heartbeat(source="bench", trajectory_id=self._id)
            self._pub.put(beat)
            self.last_ns = beat.stamp_ns
            self._done.wait(0.1)

    def stop(self) -> int:
        self._done.set()
        self._thread.join()
        return self.last_ns


def _start(bus: Bus, rec: _Recorder, preview: TrajectoryPreview) -> _Heartbeats:
    bus.publisher("arm/trajectory").put(preview)
    time.sleep(0.05)
    beats = _Heartbeats(bus, preview.trajectory_id)
    bus.publisher("arm/decision").put(Decision(trajectory_id=preview.trajectory_id, content_hash=preview.content_hash,
                                               accept=True, source="bench"))
    rec.wait(lambda: next((e for e in list(rec.events) if e.trajectory_id == preview.trajectory_id
                           and e.event in ("started", "rejected")), None), "start")
    return beats


def _joint_move(q: np.ndarray) -> TrajectoryPreview:
    for delta in (-0.2, 0.2):  # whichever way stays in the workspace box
        try:
            return bench_strokes.joint_move(q, 0, delta, LIMITS, TOOL)
        except ValueError:
            continue
    raise RuntimeError("bench arm: no joint move from here stays within the limits")


def _stop_run(bus: Bus, rec: _Recorder) -> tuple[float, float, float]:
    preview = _joint_move(rec.states[-1].q)
    beats = _start(bus, rec, preview)
    time.sleep(0.6 + _PHASE.uniform(0.0, 0.01))
    speed = float(np.max(np.abs(rec.states[-1].dq)))
    stop = Stop(reason="bench", source="bench")
    bus.publisher("arm/stop").put(stop)
    stopping = rec.first_state(lambda s: s.status == "stopping", stop.stamp_ns, "stopping state")
    still = rec.first_state(lambda s: not np.any(s.dq), stop.stamp_ns, "state at rest")
    rec.end_of(preview.trajectory_id, 10.0)
    beats.stop()
    return (stopping.stamp_ns - stop.stamp_ns) / 1e6, (still.stamp_ns - stop.stamp_ns) / 1e6, speed


def _watchdog_run(bus: Bus, rec: _Recorder) -> float:
    preview = _joint_move(rec.states[-1].q)
    beats = _start(bus, rec, preview)
    time.sleep(0.3 + _PHASE.uniform(0.0, 0.01))
    last_ns = beats.stop()
    stopping = rec.first_state(lambda s: s.status == "stopping", last_ns, "stopping state")
    rec.end_of(preview.trajectory_id, 10.0)
    return (stopping.stamp_ns - last_ns) / 1e6


def _force_run(bus: Bus, rec: _Recorder, poses: np.ndarray, limit_n: float) -> tuple[float, float] | None:
    try:
        preview = bench_strokes.press(rec.states[-1].q, poses, LIMITS, TOOL)
    except ValueError:  # the runs before left the arm where no press passes the limits: back home first
        home = bench_strokes.move_to(rec.states[-1].q, jm.HOME_Q, LIMITS, TOOL)
        beats = _start(bus, rec, home)
        rec.end_of(home.trajectory_id, home.duration_s + 30.0)
        beats.stop()
        preview = bench_strokes.press(rec.states[-1].q, poses, LIMITS, TOOL)
    t0 = time.time_ns()
    beats = _start(bus, rec, preview)
    end = rec.end_of(preview.trajectory_id, preview.duration_s + 30.0)
    beats.stop()
    if end.event != "stopped" or not end.reason.startswith("force"):
        return None
    over = rec.first_state(lambda s: s.force_n > limit_n, t0, "force over the limit")
    under = rec.first_state(lambda s: s.force_n <= limit_n, over.stamp_ns, "force back under the limit")
    still = rec.first_state(lambda s: not np.any(s.dq) and s.status != "moving", over.stamp_ns, "state at rest")
    peak = max(s.force_n for s in list(rec.states) if over.stamp_ns <= s.stamp_ns <= still.stamp_ns)
    return (under.stamp_ns - over.stamp_ns) / 1e6, peak


def _row(measure: str, values: list[float], unit: str = "ms") -> dict:
    return {"measure": measure, f"p50_{unit}": float(np.percentile(values, 50)), f"p95_{unit}": float(np.percentile(values, 95)),
            "runs": len(values)}


def bench_command(args: argparse.Namespace) -> dict:
    runs = max(3, round(2 * args.seconds))
    # The plain bus: the benchmark plays both the trajectory service and the page (two roles).
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    plain = ["--set", 'bus.certs_dir=""']
    cli = [sys.executable, "-m", "tools.cli", "run"]
    router = subprocess.Popen([*cli, "router", *plain, "--set", f'router.listen=["{endpoint}"]'],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    # Force yield off (its default too): the presses measure the force stop itself.
    arm = subprocess.Popen([*cli, "arm_jaco", *plain, "--set", f'bus.connect=["{endpoint}"]', "--set", "sim.motion=0", "--set", "arm_jaco.force_yield=false",
                            "--set", "safety.skull_keep_out=false", "--set", "safety.face_keep_out=false"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(1.0)
        with open_bus(BusSettings(connect=[endpoint], certs_dir=""), "bench", alive=False) as bus:
            rec = _Recorder(bus)
            rec.wait(lambda: rec.states[-1] if rec.states else None, "arm/state from arm_jaco", 90.0)
            stops = [_stop_run(bus, rec) for _ in range(runs)]
            watchdog = [_watchdog_run(bus, rec) for _ in range(runs)]
            head = Head(HeadParams())
            poses = bench_strokes.press_poses(head.T_base_head, head, depth_m=0.005)
            forces = [_force_run(bus, rec, poses, 5.0) for _ in range(runs)]
    finally:
        for proc in (arm, router):
            proc.terminate()
            proc.wait(10)
    tripped = [f for f in forces if f is not None]
    rows = [_row("stop: arm/stop sent -> status stopping", [s[0] for s in stops]),
            _row("stop: arm/stop sent -> zero velocity", [s[1] for s in stops]),
            _row("watchdog: last heartbeat -> status stopping", watchdog)]
    if tripped:
        rows += [_row("force: first reading over 5 N -> back under 5 N (giving way)", [f[0] for f in tripped]),
                 _row("force: peak from the trip until at rest", [f[1] for f in tripped], unit="N")]
    notes = [(f"joint speed when stopped: {np.median([s[2] for s in stops]):.3f} rad/s median (a joint move at the 0.05 m/s "
              f"comb limit); the ramp to rest takes |v| / {jm.arm_capability().acceleration[0]:.1f} rad/s^2 on joints 1-3 "
              "(the arm's own braking: 3x the planned accelerations)"),
             "stamps: the sender's message stamp to the stamp of arm_jaco's arm/state (publish time); 100 Hz control loop",
             f"force: {len(tripped)} of {runs} presses tripped the 5 N limit (sim head still: sim.motion = 0; force yield off)",
             "watchdog rule: 500 ms of silence; heartbeats every 100 ms"]
    return {"rows": rows, "notes": notes}
