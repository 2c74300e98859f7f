"""Shared fixtures: the simulated world (built once: ~1.5 s), small trajectory builders, and a watch on the arm's states and events."""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import pytest

from benchmarks import arm_strokes as bench_strokes
from common.jaco import model as jm
from common.jaco.limits import SafetyLimits, validate
from common.jaco.safety_settings import SafetySettings
from common.jaco.timing import TimedTrajectory, time_trajectory
from common.messages import ArmEvent, ArmState, TrajectoryPreview

TOOL = jm.comb_tool()
LIMITS: SafetyLimits = SafetySettings().limits(0.05)


@pytest.fixture(scope="package")
def world():
    from sim_world.settings import SimSettings, build_world

    return build_world(SimSettings(motion=0.0))  # a still head: forces repeat exactly


def slow_move(q_from: np.ndarray = jm.HOME_Q, delta_rad: float = -0.2) -> TrajectoryPreview:
    """Joint 1 turning by delta_rad from q_from at the comb speed limit (valid under the default [safety])."""
    return bench_strokes.joint_move(q_from, 0, delta_rad, LIMITS, TOOL)


def crafted(q: np.ndarray, dt: float = 0.01) -> TrajectoryPreview:
    """A correctly hashed preview of raw samples q (M, 6): what a buggy or hostile sender could send."""
    times = np.arange(len(q)) * dt
    poses = jm.forward_kinematics(q, TOOL)
    trajectory = TimedTrajectory(times, q, np.zeros_like(q), np.zeros_like(q), poses, float(times[-1]), np.zeros(6), 0.0)
    return bench_strokes.preview_of(trajectory, poses[:1])


def out_of_the_box() -> TrajectoryPreview:
    """Joint 1 by +0.3 rad from HOME, within every joint and speed limit: the comb leaves the workspace box."""
    trajectory = time_trajectory([np.array([jm.HOME_Q, jm.HOME_Q + [0.3, 0, 0, 0, 0, 0]])], TOOL)
    tips = trajectory.comb_poses[:, :3, 3]
    assert np.any(tips < LIMITS.workspace_min) or np.any(tips > LIMITS.workspace_max), "the premise of the tests using it"
    return bench_strokes.preview_of(trajectory, trajectory.comb_poses[:1])


def into_the_chest() -> TrajectoryPreview:
    """Joints 1 and 2 by -0.8 / +0.8 rad from HOME, within every other limit of [safety]: the elbow
    swings down into the simulated person's chest (5 cm into the torso keep-out at the end)."""
    trajectory = time_trajectory([np.array([jm.HOME_Q, jm.HOME_Q + [-0.8, 0.8, 0, 0, 0, 0]])], TOOL)
    without_body = replace(LIMITS, body=None)
    assert validate(trajectory.times, trajectory.q, TOOL, without_body, jm.HOME_Q) == [], "the premise of the tests using it"
    return bench_strokes.preview_of(trajectory, trajectory.comb_poses[:1])


class ArmWatch:
    """Every arm/state and arm/event the service publishes, with the time it arrived (time.time())."""

    def __init__(self, bus):
        self.states: list[ArmState] = []
        self.events: list[ArmEvent] = []
        bus.subscribe_raw(bus.key("arm/state"), lambda s: self.states.append(ArmState.decode(s.payload.to_bytes())))
        bus.subscribe_raw(bus.key("arm/event"), lambda s: self.events.append(ArmEvent.decode(s.payload.to_bytes())))

    def latest(self, timeout: float = 30.0) -> ArmState:
        deadline = time.monotonic() + timeout
        while not self.states:
            assert time.monotonic() < deadline, "no arm/state from the service"
            time.sleep(0.05)
        return self.states[-1]

    def event(self, trajectory_id: str, kinds: tuple[str, ...], timeout: float = 15.0, since: int = 0) -> ArmEvent:
        """The first event of `kinds` for `trajectory_id` among those from index `since` on."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for e in self.events[since:]:
                if e.trajectory_id == trajectory_id and e.event in kinds:
                    return e
            time.sleep(0.02)
        raise AssertionError(f"no {kinds} event for {trajectory_id}; got {[(e.trajectory_id, e.event) for e in self.events]}")

    def first(self, predicate, after_ns: int, timeout: float = 10.0) -> ArmState:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            found = next((s for s in list(self.states) if s.stamp_ns >= after_ns and predicate(s)), None)
            if found:
                return found
            time.sleep(0.02)
        raise AssertionError("no such arm/state")
