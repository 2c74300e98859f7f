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
