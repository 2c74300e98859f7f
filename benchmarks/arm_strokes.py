"""Trajectories that exercise the arm driver on the simulated arm: a slow joint move, a press into the head.

The arm benchmark (bench.py) and the tests send these as previews; real strokes come from the
trajectory service. Both are timed by the trajectory service's own timing (rest to rest, within the
joint limits and the comb speed limit) and validated against [safety] before they are returned.
"""

from __future__ import annotations

import uuid

import numpy as np

from common.jaco import model as jm
from common.jaco.limits import SafetyLimits, validate
from common.jaco.timing import TimedTrajectory, TimingSettings, time_trajectory
from common.messages import TrajectoryPreview, trajectory_hash
from services.trajectory.stroke_plan import PlannerSettings, branches

# Where the press goes: the upper left side of the head (head frame, see sim_world/head.py),
# which the arm reaches from HOME without leaving the workspace box.
PRESS_DIRECTION_HEAD = np.array([0.0, 0.71, 0.71])


def preview_of(trajectory: TimedTrajectory, comb_poses: np.ndarray, trajectory_id: str | None = None) -> TrajectoryPreview:
    """A well-formed, correctly hashed preview of `trajectory` (sampled at 100 Hz)."""
    dt = float(trajectory.times[1] - trajectory.times[0]) if len(trajectory.times) > 1 else 0.01
    q, poses = np.ascontiguousarray(trajectory.q, np.float64), np.ascontiguousarray(comb_poses, np.float64)
    trajectory_id = trajectory_id or uuid.uuid4().hex[:12]
    return TrajectoryPreview(
        frame_stamp_ns=0, frame_seq=0, trajectory_id=trajectory_id, path_id="bench",
        request_id="bench", ok=True, content_hash=trajectory_hash(trajectory_id, dt, q, poses), dt=dt, q=q, comb_poses=poses,
        duration_s=float(trajectory.duration), peak_joint_speed=np.asarray(trajectory.peak_joint_speed, np.float64),
        peak_comb_speed=float(trajectory.peak_comb_speed))


def joint_move(q_from: np.ndarray, joint: int, delta_rad: float, limits: SafetyLimits, tool: jm.Tool,
               comb_speed_m_s: float = 0.05) -> TrajectoryPreview:
    """Turn one joint (0-based) by delta_rad from q_from, rest to rest; ValueError if that breaks a limit."""
    q_to = np.array(q_from, dtype=np.float64)
    q_to[joint] += delta_rad
    trajectory = time_trajectory([np.array([q_from, q_to])], tool, limits.joints, TimingSettings(comb_speed_m_s=comb_speed_m_s))
    found = validate(trajectory.times, trajectory.q, tool, limits, q_from)
    if found:
        raise ValueError(f"joint {joint + 1} by {delta_rad:+.2f} rad: {found[0]}")
    return preview_of(trajectory, trajectory.comb_poses[:1])


def move_to(q_from: np.ndarray, q_to: np.ndarray, limits: SafetyLimits, tool: jm.Tool,
            comb_speed_m_s: float = 0.05) -> TrajectoryPreview:
    """Every joint from q_from to q_to at once, rest to rest; ValueError if that breaks a limit."""
    trajectory = time_trajectory([np.array([q_from, q_to], dtype=np.float64)], tool, limits.joints,
                                 TimingSettings(comb_speed_m_s=comb_speed_m_s))
    found = validate(trajectory.times, trajectory.q, tool, limits, np.asarray(q_from, np.float64))
    if found:
        raise ValueError(f"the move to {np.round(q_to, 2).tolist()}: {found[0]}")
    return preview_of(trajectory, trajectory.comb_poses[:1])


def press_poses(T_base_head: np.ndarray, head, depth_m: float, above_m: float = 0.06) -> np.ndarray:
    """Comb poses (N, 4, 4), teeth along the inward normal, every 5 mm from `above_m` over the scalp
    to `depth_m` past it, at PRESS_DIRECTION_HEAD of a sim_world Head placed at T_base_head."""
    start = head.project_to_surface((0.1 * PRESS_DIRECTION_HEAD / np.linalg.norm(PRESS_DIRECTION_HEAD))[None])
    normal = T_base_head[:3, :3] @ head.normal(start, scalp_only=True)[0]
    point = T_base_head[:3, :3] @ start[0] + T_base_head[:3, 3]
    z = -normal
    y = np.cross(z, [1.0, 0.0, 0.0])
    y /= np.linalg.norm(y)
    s = np.arange(above_m, -depth_m - 1e-9, -0.005)
    poses = np.repeat(np.eye(4)[None], len(s), axis=0)
    poses[:, :3, 0], poses[:, :3, 1], poses[:, :3, 2] = np.cross(y, z), y, z
    poses[:, :3, 3] = point + s[:, None] * normal
    return poses


def press(q_from: np.ndarray, poses: np.ndarray, limits: SafetyLimits, tool: jm.Tool) -> TrajectoryPreview:
    """From q_from to the first of `poses`, then along them (a press into the head): the first arm
    configuration whose trajectory passes `limits`; ValueError if none does."""
    settings = PlannerSettings(tool=tool, joints=limits.joints)
    for targets, ik, _ in branches(poses, np.asarray(q_from, np.float64), settings):
        if not ik.reachable:
            break
        trajectory = time_trajectory([np.array([q_from, ik.q[0]]), ik.q], tool, limits.joints)
        if not validate(trajectory.times, trajectory.q, tool, limits, q_from):
            return preview_of(trajectory, targets)
    raise ValueError("no arm configuration presses there within the limits")
