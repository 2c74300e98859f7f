"""studies.stroke_time splits a trajectory into transit, approach, stroke and retreat."""

from __future__ import annotations

import numpy as np
import pytest

from common.jaco import model as jm
from common.jaco.timing import TimingSettings, join_pieces, time_piece
from studies.stroke_time import breakdown

TOOL = jm.comb_tool()


def _piece(q_from, q_to):
    return time_piece(np.array([q_from, q_to]), TOOL, jm.JointLimits(), TimingSettings(comb_speed_m_s=0.05))


def test_the_transit_ends_at_the_last_rest_and_the_stroke_between_the_passes_by_its_ends():
    a = jm.HOME_Q
    b, c, d, e = (a + np.array(step) for step in ([0.3, 0, 0, 0, 0, 0], [0.3, 0.05, 0, 0, 0, 0],
                                                  [0.3, 0.05, 0.1, 0, 0, 0], [0.3, 0.05, 0.1, 0, 0.05, 0]))
    transit = _piece(a, b)
    tail = time_piece(np.array([b, c, d, e]), TOOL, jm.JointLimits(), TimingSettings(comb_speed_m_s=0.05))
    trajectory = join_pieces([transit, tail], 100.0)
    ends = jm.forward_kinematics(np.array([c, d]), TOOL)[:, :3, 3]
    got = breakdown(trajectory, TOOL, jm.JointLimits(), ends)
    assert got["transit"] == pytest.approx((len(transit[0]) - 1) / 100.0, abs=0.011)
    assert sum(got[k] for k in ("approach", "stroke", "retreat")) == pytest.approx((len(tail[0]) - 1) / 100.0, abs=0.011)
    assert min(got[k] for k in ("approach", "stroke", "retreat")) > 0.3, "each of the three moves took its share"
    tips = trajectory.comb_poses[:, :3, 3]
    enter, leave = (int(round((got["transit"] + got["approach"] + extra) * 100)) for extra in (0.0, got["stroke"]))
    assert np.linalg.norm(tips[enter] - ends[0]) < 0.005 and np.linalg.norm(tips[leave] - ends[1]) < 0.005
    assert 0 < got["stroke_at_comb_speed"] <= got["stroke"] and got["stroke_comb_speed_mean"] <= 0.05 + 1e-6
    assert 0 < got["stroke_joint_speed_use"] <= 1.0 + 1e-6 and 0 < got["stroke_joint_accel_use"] <= 1.0 + 1e-6


def test_the_time_optimal_bound_lies_between_the_speed_limits_and_the_timed_piece():
    from common.jaco.timing import path_spline
    from studies.stroke_time import optimal_time

    settings, joints = TimingSettings(comb_speed_m_s=0.05), jm.JointLimits()
    q = np.array([jm.HOME_Q, jm.HOME_Q + [0.3, 0.1, -0.2, 0.4, 0.2, 0.3]])
    timed = (len(time_piece(q, TOOL, joints, settings)[0]) - 1) / 100.0
    spline = path_spline(q, TOOL, joints, settings)
    u = np.linspace(0.0, spline.length, 2001)
    tips = jm.forward_kinematics(spline(u), TOOL)[:, :3, 3]
    at_speed_limits = max(float(np.sum(np.linalg.norm(np.diff(tips, axis=0), axis=1))) / 0.05,
                          float(np.max(np.abs(q[1] - q[0]) / joints.velocity)))
    best = optimal_time(spline, TOOL, joints, settings)
    assert at_speed_limits < best <= timed * 1.001
