"""The driver cycle by cycle on a fake clock, with the simulated arm: accepts, stops, force, watchdog."""

from __future__ import annotations

import re
from dataclasses import dataclass, replace

import numpy as np
import pytest

from benchmarks import arm_strokes as bench_strokes
from common.errors import HardwareUnavailable
from common.jaco import model as jm
from common.jaco.limits import FaceKeepOut
from common.jaco.safety_settings import SafetySettings
from common.messages import Decision, HeadEstimate, Heartbeat, Stop, UserSettings
from services.arm_jaco.arm_driver import ArmDriver, DriverSettings
from services.arm_jaco.force_yield import YieldSettings
from services.arm_jaco.sim_arm import SimArm, WorldContact
from services.arm_jaco.stop_ramp import stop_cycles
from services.arm_jaco.stroke_shift import StrokeShift

from .conftest import LIMITS, TOOL, crafted, into_the_chest, out_of_the_box, slow_move

DT = 0.01


class Harness:
    """A driver on a SimArm, a fake monotonic clock, and everything the cycles produced."""

    def __init__(self, contact=lambda T, t: 0.0, **settings):
        self.now = 0.0
        self.arm = SimArm(contact, dt=DT, clock=lambda: 1000.0 + self.now)
        self.driver = ArmDriver(self.arm, DriverSettings(**settings))
        self.states, self.events, self.strokes = [], [], []

    def accept(self, preview, **overrides):
        self.driver.preview(preview, self.now)
        decision = {"trajectory_id": preview.trajectory_id, "content_hash": preview.content_hash, "accept": True, "source": "test"}
        self.driver.decide(Decision(**{**decision, **overrides}), self.now)

    def run(self, cycles: int, beat_for: str | None = None, until=None):
        for _ in range(cycles):
            self.now += DT
            if beat_for:
                self.driver.heartbeat(Heartbeat(source="test", trajectory_id=beat_for), self.now)
            cycle = self.driver.step(self.now)
            self.states.append(cycle.state)
            self.events += cycle.events
            if cycle.stroke is not None:
                self.strokes.append(cycle.stroke)
            if until and until(cycle):
                return

    def kinds(self) -> list[str]:
        return [e.event for e in self.events]


@pytest.mark.parametrize("case", ["wrong hash", "unknown id", "not ok", "stale", "too fast", "out of the box", "through the chest"])
def test_nothing_moves_without_the_exact_accept_of_a_valid_trajectory(case):
    h = Harness(max_preview_age_s=5.0)
    preview = slow_move()
    if case == "wrong hash":
        h.accept(preview, content_hash="f" * 64)
    elif case == "unknown id":
        h.accept(preview, trajectory_id="someone-else")
    elif case == "not ok":
        h.accept(replace(preview, ok=False, reason="unreachable"))
    elif case == "stale":
        h.driver.preview(preview, h.now)
        h.now += 6.0
        h.driver.decide(Decision(trajectory_id=preview.trajectory_id, content_hash=preview.content_hash, accept=True), h.now)
    else:
        # Correctly hashed but unsafe: the driver checks again and refuses.
        unsafe = {"too fast": lambda: crafted(preview.q[::4]), "out of the box": out_of_the_box,  # too fast: 4x 0.05 m/s
                  "through the chest": into_the_chest}[case]
        h.accept(unsafe())
    h.run(120, beat_for=preview.trajectory_id)  # past the 1 s an unknown id waits for its preview
    assert h.kinds() == ["rejected"]
    words = {"wrong hash": "content hash does not match", "unknown id": "no preview 'someone-else'",
             "not ok": "not ok: unreachable", "stale": "old", "too fast": "over the 0.120 m/s limit",  # HOME is away from the head: the transit speed
             "out of the box": "leave the workspace box", "through the chest": "into the person's shoulders or chest"}[case]
    assert words in h.events[0].reason, h.events[0].reason
    assert all(s.status == "idle" for s in h.states)
    assert np.array_equal(h.states[-1].q, jm.HOME_Q), "not a single joint moved"


def test_the_torso_keep_out_is_the_drivers_own_check_and_follows_the_safety_setting():
    refused, allowed = Harness(), Harness(safety=SafetySettings(body_keep_out=False))
    for h in (refused, allowed):
        preview = into_the_chest()  # hashed and ok, as a planner without the torso check would send it
        h.accept(preview)
        h.run(5, beat_for=preview.trajectory_id)
    assert refused.kinds() == ["rejected"] and allowed.kinds() == ["started"], (refused.events, allowed.events)


@dataclass(kw_only=True)
class _FaceOnSlowMove(SafetySettings):
    """A person whose face is where `slow_move()` takes the comb (a planner without the face check
    would send that move)."""

    def limits(self, comb_speed_m_s, head_centre=None):
        limits = super().limits(comb_speed_m_s, head_centre)
        if limits.face is None:
            return limits
        preview = slow_move()
        middle = jm.forward_kinematics(preview.q[len(preview.q) // 2], TOOL)[:3, 3]
        return replace(limits, face=FaceKeepOut(middle - [0.12, 0.0, 0.0]))


def test_the_face_keep_out_is_the_drivers_own_check_too():
    refused, allowed = Harness(safety=_FaceOnSlowMove()), Harness(safety=_FaceOnSlowMove(face_keep_out=False))
    for h in (refused, allowed):
        preview = slow_move()
        h.accept(preview)
        h.run(5, beat_for=preview.trajectory_id)
    assert allowed.kinds() == ["started"], allowed.events
    assert refused.kinds() == ["rejected"] and "over the person's face" in refused.events[0].reason, refused.events


def test_an_accepted_run_plays_every_sample_then_reports_done_and_the_stroke():
    h = Harness()
    preview = slow_move()
    h.accept(preview)
    m = len(preview.q)
    h.run(m + 5, beat_for=preview.trajectory_id)
    # A cycle reads the arm, then commands: the state of cycle k shows sample k - 1 reached.
    played = np.array([s.q for s in h.states[1: m + 1]])
    assert np.allclose(played, preview.q, atol=1e-12), "the sim arm is exactly where each sample says"
    assert h.kinds() == ["started", "done"]
    assert [s.status for s in h.states[m - 2: m + 1]] == ["moving", "idle", "idle"]
    assert h.states[m - 2].progress == pytest.approx((m - 2) / (m - 1))
    (stroke,) = h.strokes
    assert stroke.trajectory_id == preview.trajectory_id
    assert np.allclose(stroke.poses, jm.forward_kinematics(preview.q, TOOL))


def test_an_accept_that_overtook_its_preview_runs_when_the_preview_arrives():
    h = Harness()
    preview = slow_move()
    h.driver.decide(Decision(trajectory_id=preview.trajectory_id, content_hash=preview.content_hash, accept=True), h.now)
    h.run(30, beat_for=preview.trajectory_id)
    assert h.kinds() == [] and h.states[-1].status == "idle", "nothing moves before the preview is here"
    h.driver.preview(preview, h.now)
    h.run(len(preview.q) + 2, beat_for=preview.trajectory_id)
    assert h.kinds() == ["started", "done"]


def test_a_stop_cancels_an_accept_still_waiting_for_its_preview():
    h = Harness()
    preview = slow_move()
    h.driver.decide(Decision(trajectory_id=preview.trajectory_id, content_hash=preview.content_hash, accept=True), h.now)
    h.driver.stop(Stop(reason="changed my mind"))
    h.driver.preview(preview, h.now)
    h.run(200, beat_for=preview.trajectory_id)
    assert h.kinds() == ["stopped"] and np.array_equal(h.states[-1].q, jm.HOME_Q)


def test_a_force_that_rises_while_stopping_for_a_stop_makes_the_comb_give_way_too():
    """A STOP, then the head moves into the comb while the arm slows down: the force over the
    limit while stopping makes the comb give way out of it, as a force trip while running does."""
    pressing = {"from": None}

    def contact(T, t):  # 6 N from 0.05 s after the stop until the comb is 2 cm away from there
        start = pressing["from"]
        if start is None or t < start[0] + 0.05:
            return 0.0
        return 6.0 if np.linalg.norm(T[:3, 3] - start[1]) < 0.02 else 0.0

    h = Harness(contact=contact)
    preview = slow_move()
    h.accept(preview)
    h.run(60, beat_for=preview.trajectory_id)
    h.driver.stop(Stop(reason="user pressed STOP", source="ui"))
    pressing["from"] = (1000.0 + h.now, jm.forward_kinematics(h.states[-1].q, TOOL)[:3, 3])
    h.run(1000, beat_for=preview.trajectory_id, until=lambda c: c.state.status == "stopped")
    assert stop_cycles(h.states[60].dq, jm.JointLimits().acceleration, DT) > 6, "the force comes during the ramp"
    assert h.kinds() == ["started", "stopped"]
    assert re.match(r"stop from ui: user pressed STOP; then force 6\.0 N over the 5\.0 N limit; gave way 5\.\d cm$",
                    h.events[1].reason), h.events[1].reason
    moved = jm.forward_kinematics(h.states[-1].q, TOOL)[:3, 3] - pressing["from"][1]
    assert np.linalg.norm(moved) > 0.045 and np.max(np.abs(h.states[-1].dq)) == 0.0


def test_a_second_accept_while_moving_is_refused():
    h = Harness()
    first = slow_move()
    h.accept(first)
    h.run(20, beat_for=first.trajectory_id)
    h.accept(slow_move(h.states[-1].q))
    h.run(1, beat_for=first.trajectory_id)
    assert h.kinds() == ["started", "rejected"] and "busy" in h.events[1].reason
    assert h.states[-1].trajectory_id == first.trajectory_id and h.states[-1].status == "moving"


def test_a_stop_halts_motion_starting_in_the_next_control_cycle():
    h = Harness()
    preview = slow_move()
    h.accept(preview)
    h.run(60, beat_for=preview.trajectory_id)  # cruising
    h.driver.stop(Stop(reason="user pressed STOP", source="ui"))
    h.run(60, beat_for=preview.trajectory_id)
    after = h.states[-60:]
    # The first state after the stop shows the last commanded velocity v0 and "stopping"; the very
    # next shows the first ramp step: the stop changed the command in the cycle it arrived.
    v0 = after[0].dq
    assert after[0].status == "stopping" and np.max(np.abs(v0)) > 0.05
    # Braking as hard as the arm may (3x the planned accelerations): at rest from the comb speed
    # within 0.08 s (issue 25: stop to standstill in 0.1 s; at the planned 0.6 rad/s^2 it took 0.2 s).
    n = stop_cycles(v0, jm.arm_capability().acceleration, DT)
    assert 3 < n <= 8
    v = np.array([s.dq for s in after[1: n + 3]])
    expected = v0[None] * np.clip(1.0 - np.arange(1, n + 3)[:, None] / n, 0.0, None)
    assert np.allclose(v, expected, atol=1e-9), "decelerating at once, at rest after n cycles, staying at rest"
    assert h.kinds() == ["started", "stopped"] and h.events[1].reason == "stop from ui: user pressed STOP"
    assert after[-1].status == "stopped" and after[-1].stop_reason == h.events[1].reason
    assert len(h.strokes) == 1, "a stopped stroke still reaches the simulated world"
    h.accept(slow_move(after[-1].q, delta_rad=-0.1))
    h.run(1)
    assert h.kinds()[-1] == "started", "after a stop the arm takes a new trajectory"


def test_heartbeat_silence_stops_the_arm_half_a_second_after_the_last_beat():
    h = Harness()
    preview = slow_move()
    h.accept(preview)
    h.run(30, beat_for=preview.trajectory_id)
    last_beat = h.now
    h.run(100, until=lambda c: c.state.status != "moving")
    assert h.states[-1].status == "stopping"
    assert 0.5 < h.now - last_beat <= 0.5 + DT + 1e-9
    h.run(100)
    assert h.kinds() == ["started", "stopped"]
    assert re.fullmatch(r"no heartbeat for 0\.5\d s \(limit 0\.50 s\)", h.events[1].reason), h.events[1].reason


NO_YIELD = YieldSettings(enabled=False)
NO_SKULL = SafetySettings(skull_keep_out=False)


def test_force_over_the_limit_makes_the_comb_give_way_out_of_the_hair_at_once(world):
    # A press 5 mm past the scalp: the skull keep-out refuses that by design, so it is off here.
    h = Harness(contact=WorldContact(world), safety=NO_SKULL, force_yield=NO_YIELD)
    poses = bench_strokes.press_poses(world.head_pose(0.0), world.head, depth_m=0.005)
    preview = bench_strokes.press(jm.HOME_Q, poses, replace(LIMITS, skull=None), TOOL)
    h.accept(preview)
    h.run(3000, beat_for=preview.trajectory_id, until=lambda c: c.state.status == "stopped")
    h.run(2)
    forces = np.array([s.force_n for s in h.states])
    statuses = [s.status for s in h.states]
    tripped = statuses.index("stopping")
    assert forces[tripped] > 5.0 and np.all(forces[:tripped] <= 5.0), "it stops on the first reading over 5 N"
    assert h.states[tripped].progress < 1.0, "before the press is over"
    assert h.kinds() == ["started", "stopped"]
    assert re.match(rf"force {forces[tripped]:.1f} N over the 5.0 N limit; gave way 5\.\d cm$", h.events[1].reason), h.events[1].reason
    start = jm.forward_kinematics(h.states[tripped].q, TOOL)
    tips = jm.forward_kinematics(np.array([s.q for s in h.states[tripped:]]), TOOL)[:, :3, 3]
    out = -start[:3, 2]  # back along the teeth, out of the hair
    along = (tips - start[:3, 3]) @ out
    assert along[-1] > 0.045, "the comb came out of the hair along its teeth"
    turn = int(np.argmin(along))
    assert along[turn] > -0.001 and turn < 15, "within 0.15 s and 1 mm it was on its way out (the joints' accelerations)"
    assert np.all(np.diff(along[turn:]) >= -1e-6), "and never went back in"
    assert forces[tripped:].max() < 5.0 + 1.0, "the force falls instead of rising after the trip"
    assert forces[-1] < 0.5 and np.max(np.abs(h.states[-1].dq)) == 0.0


def test_the_comb_gives_way_instead_of_pressing_on_past_half_the_limit(world):
    """The same press 5 mm past the scalp, with force yield on: the comb backs out as the force
    rises, the press ends without a stop and the force stays under the limit."""
    h = Harness(contact=WorldContact(world), safety=NO_SKULL, force_yield=YieldSettings(enabled=True))
    poses = bench_strokes.press_poses(world.head_pose(0.0), world.head, depth_m=0.005)
    preview = bench_strokes.press(jm.HOME_Q, poses, replace(LIMITS, skull=None), TOOL)
    h.accept(preview)
    h.run(len(preview.q) + 1, beat_for=preview.trajectory_id)
    forces = np.array([s.force_n for s in h.states])
    assert h.kinds() == ["started", "done"], h.events
    assert 2.5 < forces.max() < 5.0
    yielded = max(s.yield_m for s in h.states)
    assert 0.002 < yielded < 0.02
    assert h.events[1].reason == f"the comb gave way up to {yielded * 1000:.0f} mm to keep the force down"
    last_offset = [s.yield_m for s in h.states if s.status == "moving"][-1]
    assert h.states[-1].status == "idle"  # holding: this state reads where the last command put the arm
    planned = jm.forward_kinematics(preview.q[-1], TOOL)
    reached = jm.forward_kinematics(h.states[-1].q, TOOL)
    back = (planned[:3, 3] - reached[:3, 3]) @ planned[:3, 2]
    assert last_offset > 0.001 and back == pytest.approx(last_offset, abs=1e-3), "backed out along the teeth as reported"
    assert np.allclose(planned[:3, :3], reached[:3, :3], atol=5e-3), "the comb's orientation is kept (to 0.3 deg)"


# Stand-ins for a Jacobian that misleads the yield (as near a singular pose): one joint's column
# negated. Without the guard, wrist joint 6's turns the comb by ~2.3 deg and joint 5's pushes it
# ~2.7 mm across its teeth's line during the press below (on the arm's own accelerations).
MISLEADING = {"turns": np.array([1, 1, 1, 1, 1, -1.0]), "pushes sideways": np.array([1, 1, 1, 1, -1.0, 1])}


@pytest.mark.parametrize("guard", [True, False])
@pytest.mark.parametrize("stand_in", sorted(MISLEADING))
def test_a_yield_that_would_turn_the_comb_or_push_it_sideways_is_dropped(world, monkeypatch, guard, stand_in):
    import services.arm_jaco.arm_driver as driver_module

    h = Harness(contact=WorldContact(world), safety=NO_SKULL, force_yield=YieldSettings(enabled=True))
    poses = bench_strokes.press_poses(world.head_pose(0.0), world.head, depth_m=0.005)
    preview = bench_strokes.press(jm.HOME_Q, poses, replace(LIMITS, skull=None), TOOL)
    real, signs = jm.jacobian, MISLEADING[stand_in]
    monkeypatch.setattr(jm, "jacobian", lambda q, tool: (lambda J, pose: (J * signs, pose))(*real(q, tool)))
    if not guard:
        monkeypatch.setattr(driver_module, "_YIELD_MAX_TURN_RAD", np.inf)
        monkeypatch.setattr(driver_module, "_YIELD_MAX_SIDEWAYS_M", np.inf)
    commands = []  # what the driver sends the arm while moving: one per planned sample
    send = h.arm.command

    def command(q, v):
        if h.driver.status == "moving":
            commands.append(np.array(q))
        send(q, v)

    monkeypatch.setattr(h.arm, "command", command)
    h.accept(preview)
    h.run(len(preview.q) + 1, beat_for=preview.trajectory_id)
    assert h.kinds() == ["started", "done"] and len(commands) == len(preview.q)
    turn, sideways = 0.0, 0.0
    for q, planned in zip(commands, preview.q):
        at, plan = jm.forward_kinematics(q, TOOL), jm.forward_kinematics(planned, TOOL)
        off = at[:3, 3] - plan[:3, 3]
        turn = max(turn, float(np.linalg.norm(jm.rotation_error(at[:3, :3], plan[:3, :3]))))
        sideways = max(sideways, float(np.linalg.norm(off - (off @ plan[:3, 2]) * plan[:3, 2])))
    assert max(s.yield_m for s in h.states) > 0.002, "the comb did give way"
    if guard:
        assert turn <= np.radians(1.0) + 1e-9 and sideways <= 0.002 + 1e-9, (np.degrees(turn), sideways)
    else:  # the stand-in misleads past the guard's own bounds: what held the comb above is the guard
        assert turn > np.radians(1.5) or sideways > 0.0025, (np.degrees(turn), sideways)


def test_a_press_deeper_than_the_comb_can_give_way_still_stops_on_force(world):
    h = Harness(contact=WorldContact(world), safety=NO_SKULL, force_yield=YieldSettings(enabled=True, max_offset_m=0.001))
    poses = bench_strokes.press_poses(world.head_pose(0.0), world.head, depth_m=0.005)
    preview = bench_strokes.press(jm.HOME_Q, poses, replace(LIMITS, skull=None), TOOL)
    h.accept(preview)
    h.run(3000, beat_for=preview.trajectory_id, until=lambda c: c.state.status == "stopped")
    assert h.kinds() == ["started", "stopped"]
    assert h.events[1].reason.startswith("force ") and "the comb gave way up to 1 mm" in h.events[1].reason


def test_the_users_force_limit_applies_from_the_next_run():
    h = Harness(contact=lambda T, t: 4.0)  # a constant 4 N: under the default 5 N limit
    h.driver.user_settings(UserSettings(force_limit_n=3.0))
    first = slow_move()
    h.accept(first)
    h.run(400, beat_for=first.trajectory_id, until=lambda c: c.state.status == "stopped")
    assert h.kinds() == ["started", "stopped"] and h.events[1].reason.startswith("force 4.0 N over the 3.0 N limit")
    h.driver.user_settings(UserSettings(force_limit_n=4.5))
    second = slow_move(h.states[-1].q, delta_rad=-0.1)
    h.accept(second)
    h.run(len(second.q) + 1, beat_for=second.trajectory_id)
    assert h.kinds()[2:] == ["started", "done"]


def test_a_backend_error_faults_the_driver_and_it_refuses_to_move():
    h = Harness()
    preview = slow_move()
    h.accept(preview)
    h.run(10, beat_for=preview.trajectory_id)

    def broken():
        raise HardwareUnavailable("USB cable pulled")

    h.arm.read = broken
    h.run(2)
    assert h.kinds() == ["started", "fault"] and h.events[1].reason == "USB cable pulled"
    assert h.states[-1].status == "fault"
    h.accept(slow_move())
    h.run(1)
    assert h.kinds()[-1] == "rejected" and "fault" in h.events[-1].reason


FOLLOW = SafetySettings(follow_head=True)


def head_at(offset_m) -> HeadEstimate:
    return HeadEstimate(frame_stamp_ns=1, frame_seq=1, ok=True, centre_m=FOLLOW.head_centre + np.asarray(offset_m, float),
                        motion=np.eye(4), matched=500, rms_m=0.002)


def planned_here(preview):
    """The preview as the trajectory service sends it with follow_head: planned around the configured head."""
    return replace(preview, head_centre_m=FOLLOW.head_centre)


def test_with_follow_head_nothing_starts_without_a_head_estimate_or_after_the_head_moved():
    h = Harness(safety=FOLLOW)
    h.accept(planned_here(slow_move()))
    h.run(2)
    assert h.kinds() == ["rejected"] and "no recent head estimate" in h.events[0].reason
    h.driver.head(head_at((0.04, 0.0, 0.0)), h.now)
    preview = planned_here(slow_move())
    h.accept(preview)
    h.run(2)
    assert h.kinds()[1] == "rejected" and "the head moved 4.0 cm since this stroke was planned" in h.events[1].reason
    h.driver.head(head_at((0.12, 0.0, 0.0)), h.now)
    h.accept(planned_here(slow_move()))
    h.run(1)
    assert "not where the arm was set up for" in h.events[2].reason
    h.driver.head(head_at((0.01, 0.0, 0.0)), h.now)
    h.accept(preview)
    h.run(2, beat_for=preview.trajectory_id)
    assert h.kinds()[3] == "started"


def test_with_follow_head_a_head_that_moves_mid_stroke_stops_it_and_the_comb_gives_way():
    h = Harness(safety=FOLLOW)
    preview = planned_here(slow_move())
    h.driver.head(head_at((0.0, 0.0, 0.0)), h.now)
    h.accept(preview)
    for k in range(40):  # estimates at 25 Hz, the head still
        h.run(1, beat_for=preview.trajectory_id)
        if k % 4 == 0:
            h.driver.head(head_at((0.0, 0.0, 0.0)), h.now)
    assert h.states[-1].status == "moving"
    h.driver.head(head_at((0.0, 0.035, 0.0)), h.now)
    h.run(1, beat_for=preview.trajectory_id)
    assert h.states[-1].status == "stopping", "stopped in the cycle after the estimate came"
    assert h.states[-1].stop_reason.startswith("the head moved 3.5 cm since the stroke was planned")


def test_with_follow_head_a_head_no_longer_seen_stops_the_stroke():
    h = Harness(safety=FOLLOW)
    preview = planned_here(slow_move())
    h.driver.head(head_at((0.0, 0.0, 0.0)), h.now)
    h.accept(preview)
    h.run(45, beat_for=preview.trajectory_id)  # no estimate for 0.45 s: still fresh enough
    assert h.states[-1].status == "moving"
    h.run(10, beat_for=preview.trajectory_id)
    assert h.states[-1].status == "stopping" and "lost the head: no recent head estimate" in h.states[-1].stop_reason


def test_with_follow_head_the_rest_of_the_stroke_follows_a_head_that_moved_a_little():
    # The shift is whole near the head (in the speed zone's slow part): here that reaches slow_move.
    h = Harness(safety=replace(FOLLOW, slow_within_m=0.5))
    preview = planned_here(slow_move())
    h.driver.head(head_at((0.0, 0.0, 0.0)), h.now)
    h.accept(preview)
    h.run(40, beat_for=preview.trajectory_id)
    before = jm.forward_kinematics(np.asarray(h.states[-1].q), TOOL)
    assert np.allclose(h.states[-1].q, preview.q[38])  # still the plan (a state reads the joints the last command set)
    for k in range(100):  # the head 1.2 cm over, estimates at 25 Hz; the shift follows at 6 cm/s
        if k % 4 == 0:
            h.driver.head(head_at((0.0, 0.012, 0.0)), h.now)
        h.run(1, beat_for=preview.trajectory_id)
    assert h.states[-1].status == "moving"
    k = 138
    here = jm.forward_kinematics(np.asarray(h.states[-1].q), TOOL)
    planned = jm.forward_kinematics(preview.q[k], TOOL)
    assert np.allclose(here[:3, 3] - planned[:3, 3], [0.0, 0.012, 0.0], atol=2e-4), here[:3, 3] - planned[:3, 3]
    assert np.allclose(here[:3, :3], planned[:3, :3], atol=1e-3) and not np.allclose(here, before)
    # No jump on the way: the comb's speed stayed near the plan's (at most the shift's 6 cm/s more,
    # and the joints are solved to ~0.1 mm a sample).
    poses = jm.forward_kinematics(np.asarray([s.q for s in h.states[1:]]), TOOL)[:, :3, 3]
    plan = jm.forward_kinematics(preview.q[:len(h.states) - 1], TOOL)[:, :3, 3]
    extra = np.linalg.norm(np.diff(poses, axis=0), axis=1) - np.linalg.norm(np.diff(plan, axis=0), axis=1)
    assert extra.max() / DT < StrokeShift(0.005).speed_m_s + 0.025
    while h.driver.status == "moving":
        h.driver.head(head_at((0.0, 0.012, 0.0)), h.now)
        h.run(4, beat_for=preview.trajectory_id)
    assert h.kinds() == ["started", "done"], h.events
    assert "the stroke followed the head by up to 12 mm" in h.events[-1].reason


def test_the_stroke_does_not_follow_the_sway_inside_the_dead_band():
    h = Harness(safety=FOLLOW)
    preview = planned_here(slow_move())
    h.driver.head(head_at((0.0, 0.0, 0.0)), h.now)
    h.accept(preview)
    for k in range(120):
        if k % 4 == 0:
            h.driver.head(head_at((0.0, 0.004 * np.sin(k / 10), 0.002)), h.now)
        h.run(1, beat_for=preview.trajectory_id)
    assert np.allclose([s.q for s in h.states[1:]], preview.q[:119])  # a state reads the joints the last command set


def test_far_from_the_head_the_plan_is_not_shifted():
    h = Harness(safety=FOLLOW)  # slow_move stays 0.3 m and more from the head: beyond the slow zone's ramp
    preview = planned_here(slow_move())
    h.driver.head(head_at((0.0, 0.0, 0.0)), h.now)
    h.accept(preview)
    for k in range(120):
        if k % 4 == 0:
            h.driver.head(head_at((0.0, 0.012, 0.0)), h.now)
        h.run(1, beat_for=preview.trajectory_id)
    assert np.allclose([s.q for s in h.states[1:]], preview.q[:119])


def test_the_state_says_which_force_limit_the_arm_applies():
    h = Harness()
    h.run(2)
    assert h.states[-1].force_limit_n == 5.0  # the configured one until the user sets theirs
    h.driver.user_settings(UserSettings(force_limit_n=7.5, comb_speed_m_s=0.1))
    h.run(2)
    assert (h.states[-1].force_limit_n, h.states[-1].comb_speed_m_s) == (7.5, 0.1)


def test_with_follow_head_the_driver_checks_the_head_where_it_has_moved_on_to_since_its_frame():
    h = Harness(safety=FOLLOW)
    v = np.array([0.0, 0.04, 0.0])
    for k in range(6):  # frames every 33 ms, each estimate arriving at the driver as it is taken
        t = k / 30
        seen = replace(head_at(v * t), frame_stamp_ns=int(t * 1e9), frame_seq=k + 1)
        h.driver.head(seen, h.now + t)
    centre, why = h.driver.head_now(h.now + 5 / 30 + 0.02)
    assert why == ""
    np.testing.assert_allclose(centre, seen.centre_m + v * (FOLLOW.head_lead_s + 0.02), atol=1e-9)
    np.testing.assert_allclose(h.driver.head_centre(h.now + 5 / 30)[0], seen.centre_m)  # the estimate itself
    still = replace(FOLLOW, head_lead_s=0.0)
    h = Harness(safety=still)
    for k in range(6):
        h.driver.head(replace(head_at(v * k / 30), frame_stamp_ns=int(k / 30 * 1e9), frame_seq=k + 1), h.now + k / 30)
    np.testing.assert_allclose(h.driver.head_now(h.now + 5 / 30)[0], still.head_centre + v * 5 / 30)
