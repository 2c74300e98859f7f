"""The retract after a force stop: straight out, slowly, within the limits."""

from __future__ import annotations

import numpy as np

from common.jaco import model as jm
from services.arm_jaco.retract import plan_retract, retract_direction

from .conftest import LIMITS, TOOL

CENTRE = np.array([0.5, 0.1, 0.3])


def test_direction_backs_out_along_the_approach_unless_that_leads_into_the_head():
    approach = np.eye(4)
    approach[:3, 2] = [0.0, 0.0, -1.0]  # teeth pointing down into the hair
    comb_above = CENTRE + [0.0, 0.0, 0.1]
    assert np.allclose(retract_direction(approach, comb_above, CENTRE), [0, 0, 1])
    comb_below = CENTRE - [0.0, 0.0, 0.1]  # backing "up" from under the head would go into it
    assert np.allclose(retract_direction(approach, comb_below, CENTRE), [0, 0, -1])
    assert np.allclose(retract_direction(None, CENTRE + [0.3, 0.4, 0.0], CENTRE), [0.6, 0.8, 0])


def test_retract_moves_the_comb_along_the_line_at_the_retract_speed():
    start = jm.forward_kinematics(jm.HOME_Q, TOOL)
    direction = np.array([0.0, 0.6, 0.8])
    plan = plan_retract(jm.HOME_Q, direction, 0.05, 0.02, TOOL, LIMITS)
    assert plan.q is not None and plan.problem == "" and plan.distance_m == 0.05
    poses = jm.forward_kinematics(plan.q, TOOL)
    assert np.allclose(plan.q[0], jm.HOME_Q, atol=1e-9)
    assert np.allclose(poses[-1, :3, 3] - start[:3, 3], 0.05 * direction, atol=1e-3)
    off_line = np.linalg.norm(np.cross(poses[:, :3, 3] - start[:3, 3], direction), axis=1)
    assert off_line.max() < 2e-3, "a straight line, not a joint-space arc"
    assert np.allclose(poses[:, :3, :3], start[:3, :3], atol=2e-3), "the comb keeps its orientation"
    speed = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1) / 0.01
    assert 0.015 < speed.max() <= 0.02 * (1 + 1e-6)


def test_a_retract_that_would_leave_the_box_is_refused_rather_than_run():
    # Backing out towards -y 2 cm further than HOME's comb is from the box's -y face leaves it.
    margin = jm.forward_kinematics(jm.HOME_Q, TOOL)[1, 3] - LIMITS.workspace_min[1]
    assert 0 < margin < 0.2
    plan = plan_retract(jm.HOME_Q, np.array([0.0, -1.0, 0.0]), margin + 0.02, 0.02, TOOL, LIMITS)
    assert plan.q is None and "workspace" in plan.problem


def test_a_jump_to_another_arm_configuration_ends_the_retract_before_it(monkeypatch):
    """IK that flips configuration halfway (seen near a singular pose): the arm backs out only
    along the continuous part instead of swinging the comb across to the other solution."""
    from services.arm_jaco import retract

    real = retract.solve_path

    def flipping(poses, q0, tool, joints):
        ik = real(poses, q0, tool, joints)
        q = ik.q.copy()
        q[5:, 3] += np.pi  # from the sixth pose on: the wrist turned half round
        return type(ik)(q, ik.reports)

    monkeypatch.setattr(retract, "solve_path", flipping)
    plan = plan_retract(jm.HOME_Q, np.array([0.0, 0.6, 0.8]), 0.05, 0.02, TOOL, LIMITS)
    assert plan.q is not None and plan.distance_m == 4 * retract.STEP_M
    assert plan.problem == "only 4 of 10 retract steps are reachable"
    assert np.abs(plan.q - jm.HOME_Q).max() < 0.2, "no half turn of the wrist"
