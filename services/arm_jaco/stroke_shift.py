"""Shift the rest of a stroke with the head, for a head that moved a little since the stroke was
planned ([safety] follow_head; a move beyond head_moved_m stops the stroke instead).

The stroke starts following once the head is more than `from_m` from where the stroke was planned
(the estimate's noise and a seated person's sway, a few millimetres, stay inside that), and then
follows the whole move until the head is back within half of it. The applied shift goes toward
the wanted one at `speed_m_s` at most, so that it never jumps, and no slower than a person
shifting in the seat moves. Each planned sample is then moved by the applied shift, in full near
the head and fading out away from it as the speed zone's slow part does (`SpeedZone.nearness`): a transit from
where the arm waits passes close to a singular pose, where a shift of millimetres would take
joint speeds over their limits, and the keep-outs follow the head anyway. The sample is moved (the
comb's pose translated, its orientation kept) by two damped Gauss-Newton steps from the planned
joints, which are within 0.1 mm for the centimetre or two a shift can be.

The head's turn is not followed: the comb's path is translated, not turned.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from common.jaco import model as jm

_DAMPING = 0.01


@dataclass
class StrokeShift:
    """The shift of one run (base frame, m): `applied` is where the rest of the stroke is now."""

    from_m: float
    # At 0.02 m/s the stroke fell ~1 cm behind a head shifting 3 cm over a second (4.5 cm/s at its
    # fastest) and pressed 8.7 mm into it (6.1 N); at 0.06, with the head looked ahead 0.04 s
    # (head_motion.py), 6.4 mm (3.8 N), and a swaying person's stroke 2.6 mm (1.9 N) where it
    # had gone 7.0 mm (4.1 N): the head-shift study, 25 Dec.
    speed_m_s: float = 0.06
    applied: np.ndarray = field(default_factory=lambda: np.zeros(3))
    following: bool = False

    def wanted(self, moved: np.ndarray) -> np.ndarray:
        """The shift for a head `moved` (3,) from where the stroke was planned."""
        moved = np.asarray(moved, dtype=np.float64)
        distance = float(np.linalg.norm(moved))
        self.following = distance > (self.from_m / 2 if self.following else self.from_m)
        return moved if self.following else np.zeros(3)

    def advance(self, moved: np.ndarray, dt: float) -> np.ndarray:
        """One control cycle toward the wanted shift; the applied shift."""
        step = self.wanted(moved) - self.applied
        size = float(np.linalg.norm(step))
        reach = self.speed_m_s * dt
        self.applied = self.applied + (step if size <= reach else step * (reach / size))
        return self.applied


def shifted_joints(q: np.ndarray, offset_m: np.ndarray, tool: jm.Tool) -> np.ndarray:
    """Joints (6,) that put the comb `offset_m` (3,, base frame) from where q puts it, turned as at q."""
    q = np.asarray(q, dtype=np.float64)
    goal = jm.forward_kinematics(q, tool)
    goal[:3, 3] += offset_m
    out = q.copy()
    for _ in range(2):
        J, pose = jm.jacobian(out, tool)
        error = np.concatenate([goal[:3, 3] - pose[:3, 3], jm.rotation_error(goal[:3, :3], pose[:3, :3])])
        out = out + J.T @ np.linalg.solve(J @ J.T + _DAMPING**2 * np.eye(6), error)
    return out
