"""studies.stroke_time splits a trajectory at its rests into transit, approach, stroke and retreat."""

from __future__ import annotations

import numpy as np
import pytest

from common.jaco import model as jm
from common.jaco.timing import TimingSettings, join_pieces, time_piece
from studies.stroke_time import breakdown

TOOL = jm.comb_tool()


def _piece(q_from, q_to):
    return time_piece(np.array([q_from, q_to]), TOOL, jm.JointLimits(), TimingSettings(comb_speed_m_s=0.05))


def test_pieces_are_the_spans_between_rests():
    a = jm.HOME_Q
    b, c, d, e = (a + np.array(step) for step in ([0.3, 0, 0, 0, 0, 0], [0.3, 0.05, 0, 0, 0, 0],
                                                  [0.3, 0.05, 0.1, 0, 0, 0], [0.3, 0.05, 0.1, 0, 0.05, 0]))
    parts = [_piece(a, b), _piece(b, c), _piece(c, d), _piece(d, e)]  # transit, approach, stroke, retreat
    durations = [(len(p[0]) - 1) / 100.0 for p in parts]
    got = breakdown(join_pieces(parts, 100.0), TOOL, jm.JointLimits())
    assert [got[k] for k in ("transit", "approach", "stroke", "retreat")] == pytest.approx(durations, abs=0.011)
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
