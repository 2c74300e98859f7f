"""The driver's own check: crafted trajectories with a correct hash still fail, in plain words."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from common.jaco import model as jm
from common.jaco.limits import SkullKeepOut
from services.arm_jaco.trajectory_check import check_trajectory

from .conftest import LIMITS, TOOL, crafted, into_the_chest, out_of_the_box, slow_move


def test_a_valid_trajectory_from_where_the_arm_is_passes():
    assert check_trajectory(slow_move(), jm.HOME_Q, LIMITS, TOOL) == []


def test_too_fast_is_refused_with_the_joint_and_the_limit():
    # Joint 5 turns 0.3 rad in 0.2 s (up to 2.35 rad/s; its limit is 0.838 rad/s), starting and ending at rest.
    ramp = 0.3 * (1 - np.cos(np.linspace(0, np.pi, 21))) / 2
    q = np.repeat(jm.HOME_Q[None], 61, axis=0)
    q[20:41, 4] += ramp
    q[41:, 4] += 0.3
    reasons = check_trajectory(crafted(q), jm.HOME_Q, LIMITS, TOOL)
    assert any(r.startswith("joint 5 velocity") and "0.838 rad/s" in r for r in reasons), reasons


def test_leaving_the_box_around_the_head_is_refused():
    reasons = check_trajectory(out_of_the_box(), jm.HOME_Q, LIMITS, TOOL)
    assert reasons and all("leave the workspace box" in r for r in reasons), reasons


def test_an_elbow_through_the_chest_is_refused_in_words():
    reasons = check_trajectory(into_the_chest(), jm.HOME_Q, LIMITS, TOOL)
    assert len(reasons) == 1 and "cm into the person's shoulders or chest at 8." in reasons[0], reasons


def test_a_comb_through_the_head_is_refused_in_words():
    preview = slow_move()
    tip = jm.forward_kinematics(preview.q[-1], TOOL)[:3, 3]
    # A head whose crown is 2 cm above where the move ends: the comb ends up 2 cm inside it.
    skull = SkullKeepOut(tip - np.array(SkullKeepOut.CRANIUM_OFFSET) - [0.0, 0.0, SkullKeepOut.CRANIUM_AXES[2] - 0.02])
    reasons = check_trajectory(preview, jm.HOME_Q, replace(LIMITS, skull=skull), TOOL)
    assert len(reasons) == 1 and "mm into the head or neck" in reasons[0] and "(at most 3 mm)" in reasons[0], reasons


def test_a_start_away_from_the_arm_and_a_wrong_sample_period_are_refused():
    preview = slow_move()
    moved = jm.HOME_Q + np.array([0.0, 0.0, 0.05, 0, 0, 0])
    assert any("starts 2.86 deg away from where joint 3 is now" in r for r in check_trajectory(preview, moved, LIMITS, TOOL))
    q = np.repeat(jm.HOME_Q[None], 10, axis=0)
    assert any("not spaced 0.010 s apart" in r for r in check_trajectory(crafted(q, dt=0.02), jm.HOME_Q, LIMITS, TOOL))
