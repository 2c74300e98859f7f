"""The validator: each kind of violation caught on a crafted trajectory, nothing on a good one."""

from __future__ import annotations

import numpy as np
import pytest

from common.jaco import model as jm
from common.jaco.limits import (
    BodyKeepOut,
    FaceKeepOut,
    HeadKeepOut,
    SafetyLimits,
    SkullKeepOut,
    ViolationKind,
    pose_violations,
    validate,
)
from common.jaco.safety_settings import SafetySettings

DT = 0.01
TOOL = jm.comb_tool()


def _loose(**overrides) -> SafetyLimits:
    """Joint limits as shipped; Cartesian limits out of the way unless a test sets them."""
    values = dict(workspace_min=np.full(3, -5.0), workspace_max=np.full(3, 5.0), comb_speed_m_s=10.0, max_duration_s=600.0)
    values.update(overrides)
    return SafetyLimits(**values)


def _cycloid(joint: int, amplitude: float, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """Rest-to-rest move of one joint from HOME: peak velocity 2A/T, acceleration 2 pi A/T^2,
    jerk 4 pi^2 A/T^3, and zero acceleration at both ends."""
    times = np.arange(int(round(duration / DT)) + 1) * DT
    phase = times / duration
    q = np.tile(jm.HOME_Q, (len(times), 1))
    q[:, joint] += amplitude * (phase - np.sin(2 * np.pi * phase) / (2 * np.pi))
    return times, q


def _kinds(violations) -> set[ViolationKind]:
    return {v.kind for v in violations}


def test_a_gentle_trajectory_passes():
    times, q = _cycloid(0, 0.2, 2.0)
    assert validate(times, q, TOOL, _loose(), q_current=jm.HOME_Q) == []


def test_joint_range_of_joint_2():
    times, q = _cycloid(1, 0.1, 2.0)
    q[:, 1] += np.radians(313.0) - jm.HOME_Q[1] - 0.05  # ends 0.05 rad past the upper limit
    found = validate(times, q, TOOL, _loose())
    assert _kinds(found) == {ViolationKind.JOINT_RANGE} and found[0].joint == 1
    assert found[0].value == pytest.approx(np.radians(313.0) + 0.05)


def test_velocity():
    times, q = _cycloid(0, 3.5, 10.0)  # peak 0.70 rad/s > 0.628; acceleration 0.22, jerk 0.14
    found = validate(times, q, TOOL, _loose())
    assert _kinds(found) == {ViolationKind.VELOCITY} and found[0].joint == 0
    assert found[0].value == pytest.approx(0.70, abs=0.005)


def test_acceleration():
    times, q = _cycloid(0, 0.23, 1.5)  # acceleration 0.64 > 0.6; velocity 0.31, jerk 2.7
    assert _kinds(validate(times, q, TOOL, _loose())) == {ViolationKind.ACCELERATION}


def test_jerk():
    # +0.3 rad/s^2 for 1 s, then -0.3 for 1 s: speed and acceleration fine, acceleration steps.
    t = np.arange(201) * DT
    accel = np.where(t < 1.0, 0.3, -0.3)
    velocity = np.concatenate([[0.0], np.cumsum(accel[:-1]) * DT])
    q = np.tile(jm.HOME_Q, (len(t), 1))
    q[:, 3] += np.concatenate([[0.0], np.cumsum(velocity[:-1]) * DT])
    found = validate(t, q, TOOL, _loose())
    assert _kinds(found) == {ViolationKind.JERK} and found[0].joint == 3


def test_a_trajectory_that_starts_moving_is_caught_by_the_rest_padding():
    times = np.arange(101) * DT
    q = np.tile(jm.HOME_Q, (101, 1))
    q[:, 0] += 0.3 * times  # 0.3 rad/s from the first sample on, and still moving at the end
    found = validate(times, q, TOOL, _loose())
    assert {ViolationKind.ACCELERATION, ViolationKind.JERK} <= _kinds(found)
    assert ViolationKind.VELOCITY not in _kinds(found)


def test_comb_speed_workspace_duration_and_start_state():
    times, q = _cycloid(0, 0.2, 2.0)  # the comb moves ~0.1 m at up to ~0.1 m/s
    tips = jm.forward_kinematics(q, TOOL)[:, :3, 3]
    assert _kinds(validate(times, q, TOOL, _loose(comb_speed_m_s=0.02))) == {ViolationKind.COMB_SPEED}
    box = _loose(workspace_min=tips.min(0) - 0.01, workspace_max=tips.max(0) - [0.0, 0.0, 0.005] + 0.0)
    found = validate(times, q, TOOL, box)
    assert _kinds(found) == {ViolationKind.WORKSPACE} and found[0].value == pytest.approx(0.005, abs=1e-6)
    assert _kinds(validate(times, q, TOOL, _loose(max_duration_s=1.5))) == {ViolationKind.DURATION}
    off = jm.HOME_Q + np.r_[0, 0, 0.05, 0, 0, 0]
    found = validate(times, q, TOOL, _loose(), q_current=off)
    assert _kinds(found) == {ViolationKind.START_STATE} and found[0].joint == 2


def test_head_keep_out_for_links_and_for_the_comb():
    times, q = _cycloid(0, 0.2, 2.0)
    frames = jm.forward_kinematics_frames(q[100])
    elbow = frames[2, :3, 3]
    found = validate(times, q, TOOL, _loose(head=HeadKeepOut(elbow + [0.0, 0.0, 0.05], 0.08, 0.01)))
    assert _kinds(found) == {ViolationKind.HEAD_KEEP_OUT}
    tip = jm.forward_kinematics(q[100], TOOL)[:3, 3]
    away = tip - 0.095 * frames[6, :3, 2]  # head centre beside the tip, clear of the hand's links
    assert _kinds(validate(times, q, TOOL, _loose(head=HeadKeepOut(away, 0.09, 0.01)))) >= {ViolationKind.HEAD_KEEP_OUT}
    assert validate(times, q, TOOL, _loose(head=HeadKeepOut(tip + [0.0, 0.0, 0.5], 0.09, 0.01))) == []


def test_body_keep_out_catches_an_elbow_in_the_chest_and_not_an_arm_above_the_shoulders():
    times, q = _cycloid(0, 0.2, 2.0)
    elbow = jm.forward_kinematics_frames(q[100])[2, :3, 3]
    chest = BodyKeepOut(elbow + [0.0, 0.0, 0.02], 0.05, 0.05)  # the elbow 2 cm under its top
    found = validate(times, q, TOOL, _loose(body=chest))
    assert _kinds(found) == {ViolationKind.BODY_KEEP_OUT} and 0.015 < found[0].value <= 0.05
    beside = BodyKeepOut(elbow + [0.6, 0.6, 0.02], 0.05, 0.05)  # the same cylinder 0.85 m away
    assert validate(times, q, TOOL, _loose(body=beside)) == []
    person = BodyKeepOut.below_head(np.array([0.4, 0.05, 0.55]))
    assert person.intrusion(np.array([0.37, 0.05, 0.30])) == pytest.approx(0.08)  # 8 cm under the shoulders
    assert person.intrusion(np.array([0.37, 0.05, 0.40])) < 0  # above the shoulders: the neck and chin
    assert person.intrusion(np.array([0.37, 0.35, 0.30])) < 0  # beside the shoulder


def test_pose_violations_are_validates_per_pose_checks_without_the_timing():
    # The planner screens untimed joint paths with these: they must find what validate finds of the
    # same kinds at the same samples, and nothing of the timing (here the move is far too fast).
    times, q = _cycloid(1, 1.2, 0.3)
    elbow = jm.forward_kinematics_frames(q[15])[2, :3, 3]
    limits = _loose(comb_speed_m_s=0.05, head=HeadKeepOut(elbow + [0.0, 0.0, 0.05], 0.08, 0.01),
                    body=BodyKeepOut(elbow + [0.0, 0.0, 0.02], 0.05, 0.05),
                    workspace_min=np.full(3, -5.0), workspace_max=np.array([5.0, 5.0, elbow[2] + 0.3]))
    timed = validate(times, q, TOOL, limits)
    per_pose = {ViolationKind.JOINT_RANGE, ViolationKind.WORKSPACE, ViolationKind.HEAD_KEEP_OUT, ViolationKind.BODY_KEEP_OUT}
    assert {ViolationKind.VELOCITY, ViolationKind.COMB_SPEED} <= _kinds(timed)
    screened = pose_violations(q, TOOL, limits)
    assert _kinds(screened) >= {ViolationKind.HEAD_KEEP_OUT, ViolationKind.BODY_KEEP_OUT}
    assert sorted(map(str, screened)) == sorted(str(v) for v in timed if v.kind in per_pose)
    assert pose_violations(q[:1], TOOL, _loose()) == []


def test_skull_keep_out_checks_the_ends_of_the_comb_and_allows_a_few_mm():
    times, q = _cycloid(0, 0.2, 2.0)
    poses = jm.forward_kinematics(q, TOOL)
    end = poses[:, :3, 3] + 0.03 * poses[:, :3, 0]  # one end of the row of teeth
    lowest = end[np.argmin(end[:, 2])]
    crown = np.array(SkullKeepOut.CRANIUM_OFFSET) + [0.0, 0.0, SkullKeepOut.CRANIUM_AXES[2]]

    def head_under(depth_m):  # a head whose crown is `depth_m` above that end at its lowest
        return SkullKeepOut(lowest - crown + [0.0, 0.0, depth_m])

    assert validate(times, q, TOOL, _loose(skull=head_under(0.002))) == [], "2 mm is within the allowance"
    found = validate(times, q, TOOL, _loose(skull=head_under(0.02)))
    assert _kinds(found) == {ViolationKind.SKULL_KEEP_OUT} and found[0].value == pytest.approx(0.02, abs=1e-3)
    upright = np.eye(4)
    upright[:3, :3] = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]  # tool x (the row of teeth) pointing down
    upright[:3, 3] = lowest + [0.0, 0.0, 0.01]
    head = head_under(0.0)
    assert head.intrusion(upright[:3, 3]) == pytest.approx(-0.01, abs=1e-3), "the origin 1 cm above the crown"
    assert head.comb_intrusion(upright[None])[0] == pytest.approx(0.02, abs=1e-3), "its lower end 2 cm into it"


def test_the_skull_keep_out_is_the_sim_heads_cranium_and_neck():
    centre = np.array([0.4, 0.05, 0.55])
    head = SkullKeepOut.of_head(centre)
    crown = centre + np.array(SkullKeepOut.CRANIUM_OFFSET) + [0.0, 0.0, SkullKeepOut.CRANIUM_AXES[2]]
    assert head.intrusion(crown) == pytest.approx(0.0, abs=1e-9)
    assert head.intrusion(crown - [0.0, 0.0, 0.028]) == pytest.approx(0.028, abs=1e-3)
    neck = centre + [-0.02, 0.0, -0.17]
    assert head.intrusion(neck + [0.0, 0.05, 0.0]) == pytest.approx(0.006, abs=1e-3)  # 6 mm inside its 5.6 cm radius
    assert head.intrusion(neck + [0.0, 0.07, 0.0]) < 0 and head.intrusion(centre + [0.0, 0.0, 0.2]) < 0


def test_the_face_keep_out_holds_the_brow_cheeks_nose_and_chin_and_leaves_the_hair_out():
    centre = np.array([0.4, 0.05, 0.55])
    face = FaceKeepOut.of_head(centre)
    inside = {"brow": [0.095, 0.0, 0.02], "nose tip": [0.112, 0.0, -0.032], "cheek": [0.07, 0.05, -0.04],
              "chin": [0.07, 0.0, -0.13], "a comb 3 cm off the nose": [0.14, 0.0, -0.03]}
    outside = {"front hairline": [0.08, 0.0, 0.06], "crown": [-0.02, 0.0, 0.12], "above the ear": [-0.01, 0.08, 0.04],
               "behind the ear": [-0.04, 0.07, -0.02], "the back of the head": [-0.1, 0.0, 0.0],
               "the arm at rest, 20 cm in front": [0.2, 0.0, -0.03], "under the chin": [0.05, 0.0, -0.2]}
    for name, p in inside.items():
        assert face.intrusion(centre + p) > 0.004, name
    for name, p in outside.items():
        assert face.intrusion(centre + p) < 0, name
    # its sides: the wedge's planes, distances in metres; 10 deg inside one at 0.1 m from the axis
    azimuth = np.radians(face.half_angle_deg - 10.0)
    side = centre + 0.1 * np.array([np.cos(azimuth), np.sin(azimuth), 0.0])
    assert face.intrusion(side) == pytest.approx(0.1 * np.sin(np.radians(10.0)), abs=1e-9)


def test_a_comb_over_the_face_is_refused_at_either_end_of_its_teeth():
    times, q = _cycloid(0, 0.2, 2.0)
    poses = jm.forward_kinematics(q, TOOL)
    end = poses[:, :3, 3] + 0.03 * poses[:, :3, 0]  # one end of the row of teeth, as the skull check takes it
    last = end[-1]
    # a face whose top lies 1 cm above where that end stops, its nose pointing at it
    top = FaceKeepOut(np.zeros(3)).top_m
    face = FaceKeepOut(last - [0.10, 0.0, top - 0.01])
    assert face.intrusion(last) == pytest.approx(0.01, abs=1e-6)
    found = validate(times, q, TOOL, _loose(face=face))
    assert _kinds(found) == {ViolationKind.FACE_KEEP_OUT} and found[0].value == pytest.approx(face.comb_intrusion(poses).max())
    assert validate(times, q, TOOL, _loose(face=FaceKeepOut(last - [0.10, 0.0, top + 0.02]))) == [], "2 cm under the end: clear"
    assert ViolationKind.FACE_KEEP_OUT in _kinds(pose_violations(q, TOOL, _loose(face=face)))


def test_the_face_keep_out_is_on_by_default_and_follows_the_head_it_is_given():
    settings = SafetySettings()
    moved = settings.head_centre + [0.0, 0.06, 0.0]
    assert np.allclose(settings.limits(0.05).face.centre, settings.head_centre)
    assert np.allclose(settings.limits(0.05, moved).face.centre, moved)
    assert SafetySettings(face_keep_out=False).limits(0.05).face is None


def test_the_safety_settings_keep_the_torso_out_by_default_under_the_configured_head():
    moved = SafetySettings(head_x_m=0.5, head_y_m=-0.1, head_z_m=0.6)
    body = moved.limits(0.05).body
    assert body is not None
    assert np.allclose(body.top, BodyKeepOut.below_head(moved.head_centre).top)
    chest = moved.head_centre + [0.0, 0.0, -0.25]  # a point in the chest of that person, not of the default one
    assert body.intrusion(chest) > 0 and SafetySettings().limits(0.05).body.intrusion(chest) < 0
    assert SafetySettings(body_keep_out=False).limits(0.05).body is None
    assert np.allclose(moved.limits(0.05).skull.centre, SkullKeepOut.of_head(moved.head_centre).centre)
    assert SafetySettings(skull_keep_out=False).limits(0.05).skull is None


def test_bad_sampling_and_non_finite_angles():
    times, q = _cycloid(0, 0.2, 2.0)
    skewed = times.copy()
    skewed[50:] += 0.003
    assert _kinds(validate(skewed, q, TOOL, _loose())) == {ViolationKind.SAMPLING}
    broken = q.copy()
    broken[7, 2] = np.nan
    found = validate(times, broken, TOOL, _loose())
    assert _kinds(found) == {ViolationKind.SAMPLING} and found[0].sample == 7
    assert _kinds(validate(times, q[:, :5], TOOL, _loose())) == {ViolationKind.SAMPLING}


def test_the_keep_outs_worst_values_are_those_of_the_points_one_by_one():
    """The validator works on coordinate arrays with the samples last (for speed); its worst head,
    body and skull values must be those of each link point and comb point taken on its own."""
    rng = np.random.default_rng(5)
    limits = SafetySettings().limits(0.05)
    q = jm.HOME_Q + rng.normal(0.0, 0.8, (400, 6))
    frames = jm.forward_kinematics_frames(q)
    combs = frames[:, -1] @ TOOL.T_ee_tool
    # The reference: 5 points per link segment (as the validator samples them), each point alone.
    t = np.linspace(0.0, 1.0, 5, endpoint=False)
    origins = frames[:, :, :3, 3]
    links = [[o[i] + (o[i + 1] - o[i]) * s for i in range(jm.N_JOINTS) for s in t] + [o[-1]] for o in origins]
    head, body, skull = limits.head, limits.body, limits.skull
    head_in = [max(head.radius_m - min(np.linalg.norm(p - head.centre) for p in pts),
                   head.radius_m - head.comb_depth_m - np.linalg.norm(c[:3, 3] - head.centre)) for pts, c in zip(links, combs)]
    body_in = [max(float(body.intrusion(p)) for p in pts) for pts in links]
    skull_in = [max(float(skull.intrusion(c[:3, 3] + e * c[:3, 0])) for e in (-0.03, 0.0, 0.03)) for c in combs]
    found = {v.kind: v for v in pose_violations(q, TOOL, limits)}
    for kind, values, allowance in ((ViolationKind.HEAD_KEEP_OUT, head_in, 0.0), (ViolationKind.BODY_KEEP_OUT, body_in, 0.0),
                                    (ViolationKind.SKULL_KEEP_OUT, skull_in, skull.allowance_m)):
        worst = int(np.argmax(values))
        assert values[worst] > allowance, f"the random arms must violate {kind.value} for this test to mean anything"
        assert found[kind].sample == worst and found[kind].value == pytest.approx(values[worst], abs=1e-12)
