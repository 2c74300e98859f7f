"""Giving way on arrays: the direction out of the hair, the joints' limits on every step, when it ends."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from common.jaco import model as jm
from common.jaco.limits import workspace_around
from services.arm_jaco.give_way import GiveWay, GiveWaySettings, out_of_hair

from .conftest import LIMITS, TOOL

DT = 0.01
HEAD = np.array([0.40, 0.05, 0.55])


def pose_at(position, teeth):
    pose = np.eye(4)
    pose[:3, 2] = np.asarray(teeth, float) / np.linalg.norm(teeth)
    pose[:3, 3] = position
    return pose


def test_out_of_the_hair_is_back_along_the_teeth_unless_that_leads_into_the_head():
    above = HEAD + [0.0, 0.0, 0.12]
    assert np.allclose(out_of_hair(pose_at(above, [0.2, 0.0, -1.0]), HEAD), -np.array([0.2, 0.0, -1.0]) / np.hypot(0.2, 1.0))
    # Teeth pointing away from the head: backing along them would go in; go straight away instead.
    assert np.allclose(out_of_hair(pose_at(above, [0.0, 0.0, 1.0]), HEAD), [0.0, 0.0, 1.0])


def run(give_way: GiveWay, q, v, force, cycles=1000):
    qs, vs = [np.array(q, float)], [np.array(v, float)]
    for k in range(cycles):
        target = give_way.step(qs[-1], vs[-1], force(k, qs[-1]))
        if target is None:
            break
        vs.append((target - qs[-1]) / DT)
        qs.append(target)
    return np.array(qs), np.array(vs)


def test_it_backs_out_within_the_arms_limits_and_ends_once_far_enough_with_the_force_gone():
    q0 = jm.HOME_Q
    settings = GiveWaySettings(distance_m=0.03, max_distance_m=0.1, speed_m_s=0.05)
    give_way = GiveWay(settings, q0, TOOL, LIMITS, 5.0, HEAD, DT)
    qs, vs = run(give_way, q0, np.zeros(6), lambda k, q: 6.0 if k < 20 else 0.5)
    joints = LIMITS.joints
    assert np.all(np.abs(vs) <= joints.velocity + 1e-9)
    assert np.all(np.abs(np.diff(vs, axis=0)) <= jm.arm_capability(joints).acceleration * DT + 1e-9)
    moved = [give_way.moved_m(q) for q in qs]
    assert np.all(np.diff(moved) >= -1e-9) and 0.03 <= moved[-1] < 0.035
    assert give_way.done and give_way.problem == ""
    tips = jm.forward_kinematics(qs, TOOL)[:, :3, 3]
    off_line = tips - tips[0] - np.outer(moved, give_way.direction)
    assert np.max(np.linalg.norm(off_line, axis=1)) < 0.002, "straight out, not sideways"


def test_a_force_that_stays_high_is_followed_out_to_the_maximum_and_said():
    settings = GiveWaySettings(distance_m=0.02, max_distance_m=0.06, speed_m_s=0.05)
    give_way = GiveWay(settings, jm.HOME_Q, TOOL, LIMITS, 5.0, HEAD, DT)
    qs, _ = run(give_way, jm.HOME_Q, np.zeros(6), lambda k, q: 7.0)
    assert 0.06 <= give_way.moved_m(qs[-1]) < 0.065
    assert give_way.problem == "the force stayed over 1.5 N all the way"


def test_motion_along_the_path_is_shed_within_the_arms_accelerations():
    v_path = np.array([0.2, 0.0, 0.0, 0.0, 0.0, 0.0])
    give_way = GiveWay(GiveWaySettings(), jm.HOME_Q, TOOL, LIMITS, 5.0, HEAD, DT)
    _, vs = run(give_way, jm.HOME_Q, v_path, lambda k, q: 6.0, cycles=100)
    assert np.all(np.abs(np.diff(vs, axis=0)) <= jm.arm_capability(LIMITS.joints).acceleration * DT + 1e-9)
    assert abs(vs[-1][0]) < 0.05, "joint 1's path motion is gone after a second"


def test_a_step_that_would_leave_the_workspace_ends_giving_way_with_the_reason():
    tip = jm.forward_kinematics(jm.HOME_Q, TOOL)[:3, 3]
    low, high = workspace_around(tip, 0.01)  # a 1 cm box around the comb
    give_way = GiveWay(GiveWaySettings(), jm.HOME_Q, TOOL, replace(LIMITS, workspace_min=low, workspace_max=high), 5.0, HEAD, DT)
    qs, _ = run(give_way, jm.HOME_Q, np.zeros(6), lambda k, q: 6.0)
    assert give_way.done and give_way.problem.startswith("the comb could not give way further")
    assert give_way.moved_m(qs[-1]) == pytest.approx(0.01, abs=0.002)


def test_settings_are_checked():
    with pytest.raises(ValueError):
        GiveWaySettings(distance_m=0.2, max_distance_m=0.1)
    with pytest.raises(ValueError):
        GiveWaySettings(release_fraction=1.0)

