"""The retract after a force stop: the comb backs out of the hair, slowly, along a straight line.

Direction: back along the stroke's approach (against the teeth of the approach pose, which point
into the hair), provided that leads away from the head; otherwise straight away from the head
centre. The line keeps the comb's orientation, is sampled every `STEP_M`, solved by the planner's
IK from the arm's joints at rest, timed at `speed_m_s` within the joint limits and validated
(joints, speeds, workspace box, torso keep-out, start state). The head keep-out sphere and the
skull keep-out are not checked: the comb may already be inside them when the force rose, and the
line leads out. When only part of the line is reachable, the arm retracts along that part.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from common.jaco import model as jm
from common.jaco.inverse_kinematics import solve_path
from common.jaco.limits import SafetyLimits, validate
from common.jaco.timing import TimingSettings, time_trajectory

STEP_M = 0.005
MAX_JOINT_STEP_RAD = 0.1  # per 5 mm step of the comb; more is a jump to another configuration
LINE_TOLERANCE_M = 0.005


@dataclass(frozen=True)
class RetractPlan:
    """Joint samples q (M, 6) rad at the control rate from rest to rest (None: no retract), how far
    the comb backs out (m), and why it is shorter than asked or absent ("" when it is complete)."""

    q: np.ndarray | None
    distance_m: float
    problem: str


def retract_direction(approach_pose: np.ndarray | None, comb_position: np.ndarray, head_centre: np.ndarray) -> np.ndarray:
    """Unit vector (base frame) the comb backs out along; approach_pose (4, 4) is the stroke's first comb pose."""
    away = np.asarray(comb_position, dtype=np.float64) - np.asarray(head_centre, dtype=np.float64)
    away /= max(float(np.linalg.norm(away)), 1e-9)
    if approach_pose is not None:
        back = -np.asarray(approach_pose, dtype=np.float64)[:3, 2]
        if back @ away > 0:
            return back / np.linalg.norm(back)
    return away


def plan_retract(
    q_now: np.ndarray, direction: np.ndarray, distance_m: float, speed_m_s: float, tool: jm.Tool, limits: SafetyLimits
) -> RetractPlan:
    """The retract from joint angles q_now (6,) rad at rest, `distance_m` along `direction`."""
    q_now = np.asarray(q_now, dtype=np.float64)
    steps = int(np.ceil(distance_m / STEP_M - 1e-9))
    if steps == 0:
        return RetractPlan(None, 0.0, "no retract distance is set")
    start = jm.forward_kinematics(q_now, tool)
    poses = np.repeat(start[None], steps + 1, axis=0)
    poses[:, :3, 3] += np.linspace(0.0, distance_m, steps + 1)[:, None] * np.asarray(direction, dtype=np.float64)
    ik = solve_path(poses, q_now, tool, limits.joints)
    reached = next((i for i, r in enumerate(ik.reports) if r.failure is not None), len(poses))
    # A solution far from its neighbour in joint space is another arm configuration: moving
    # there swings the comb off the line (seen near a singular pose: through the head). Stop before it.
    path = np.vstack([q_now, ik.q[1:reached]])
    jumps = np.flatnonzero(np.max(np.abs(np.diff(path, axis=0)), axis=1) > MAX_JOINT_STEP_RAD)
    if jumps.size:
        reached = int(jumps[0]) + 1  # poses 0 .. jumps[0] are continuous
    if reached < 2:
        return RetractPlan(None, 0.0, "the arm cannot move the comb back along the retract line")
    problem = "" if reached == len(poses) else f"only {reached - 1} of {steps} retract steps are reachable"
    timing = TimingSettings(comb_speed_m_s=speed_m_s, control_rate_hz=limits.control_rate_hz)
    trajectory = time_trajectory([np.vstack([q_now, ik.q[1:reached]])], tool, limits.joints, timing)
    checks = replace(limits, head=None, skull=None, comb_speed_m_s=speed_m_s, speed_zone=None)
    violations = validate(trajectory.times, trajectory.q, tool, checks, q_now)
    if violations:
        return RetractPlan(None, 0.0, f"the retract would break a limit ({violations[0]})")
    tips = jm.forward_kinematics(trajectory.q, tool)[:, :3, 3] - start[:3, 3]
    along = tips @ np.asarray(direction, dtype=np.float64)
    off_line = np.linalg.norm(tips - along[:, None] * np.asarray(direction, dtype=np.float64), axis=1)
    if off_line.max() > LINE_TOLERANCE_M or along.min() < -LINE_TOLERANCE_M:
        return RetractPlan(None, 0.0, f"the retract would leave its line by {1000 * off_line.max():.0f} mm")
    return RetractPlan(trajectory.q, (reached - 1) * STEP_M, problem)
