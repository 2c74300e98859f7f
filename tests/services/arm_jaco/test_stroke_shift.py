"""Shifting the rest of a stroke with a head that moved a little (stroke_shift.py), on arrays."""

from __future__ import annotations

import numpy as np

from common.jaco import model as jm
from services.arm_jaco.stroke_shift import StrokeShift, shifted_joints


def test_stroke_shift_starts_past_the_dead_band_follows_the_whole_move_and_never_jumps():
    shift = StrokeShift(from_m=0.005, speed_m_s=0.02)
    assert not np.any(shift.advance([0.0, 0.004, 0.0], 0.01))  # inside the band: no shift
    steps = [shift.advance([0.0, 0.01, 0.0], 0.01).copy() for _ in range(80)]
    assert np.allclose(np.diff(np.array(steps)[:, 1])[:40], 0.0002)  # 2 cm/s toward it
    assert np.allclose(steps[-1], [0.0, 0.01, 0.0])  # then all of the move, not the move less the band
    shift.advance([0.0, 0.003, 0.0], 0.01)
    assert shift.following  # back within the band but not within half of it: still following
    shift.advance([0.0, 0.002, 0.0], 0.01)
    assert not shift.following


def test_shifted_joints_move_the_comb_by_the_offset_and_keep_its_turn():
    tool = jm.comb_tool()
    q = jm.HOME_Q + np.array([0.2, -0.1, 0.15, 0.3, -0.2, 0.1])
    offset = np.array([0.012, -0.008, 0.015])
    moved = shifted_joints(q, offset, tool)
    a, b = jm.forward_kinematics(q, tool), jm.forward_kinematics(moved, tool)
    assert np.linalg.norm(b[:3, 3] - a[:3, 3] - offset) < 1e-4
    assert np.linalg.norm(jm.rotation_error(a[:3, :3], b[:3, :3])) < 1e-3
