"""Messages and views for the bridge's tests: a hair mask, a planner answer, a trajectory preview."""

from __future__ import annotations

import numpy as np

from common.messages import (
    ArmEvent,
    PathCandidate,
    PathRequest,
    TrajectoryPreview,
    trajectory_hash,
)
from services.ui_bridge.shown_views import ShownView

W, H = 64, 48
K = np.array([[50.0, 0, 32], [0, 50.0, 24], [0, 0, 1]])
HAIR = (slice(10, 30), slice(20, 50))  # rows, columns of the hair in hair_mask()
ON_HAIR, OFF_HAIR = (30.0, 15.0), (5.0, 40.0)  # (x, y)


def hair_mask() -> np.ndarray:
    mask = np.zeros((H, W), np.uint8)
    mask[HAIR] = 1
    return mask


def view(seq: int = 5, mask: np.ndarray | None = None) -> ShownView:
    return ShownView(seq, seq * 1_000_000, W, H, hair_mask() if mask is None else mask, seq, K, np.eye(4))


def candidate(req: PathRequest, ok: bool = True, reason: str = "") -> PathCandidate:
    points = np.array([[req.x, req.y], [req.x + 2, req.y + 5], [req.x + 3, req.y + 10]], np.float32)
    return PathCandidate(frame_stamp_ns=0, frame_seq=req.frame_seq, request_id=req.request_id, path_id="path1", ok=ok,
                         reason=reason, method=req.method, points=points if ok else np.zeros((0, 2), np.float32))


def preview(req: PathRequest, ok: bool = True, reason: str = "", tamper: bool = False) -> TrajectoryPreview:
    q = np.linspace(0, 1, 60).reshape(10, 6)
    poses = np.tile(np.eye(4), (3, 1, 1))
    poses[:, :3, 3] = [[0.0, 0.0, 1.0], [0.02, 0.04, 1.0], [0.03, 0.08, 1.0]]  # in front of the camera (identity pose)
    digest = trajectory_hash("traj1", 0.01, q, poses)
    if tamper:
        q = q + 1e-3
    return TrajectoryPreview(frame_stamp_ns=0, frame_seq=req.frame_seq, trajectory_id="traj1", path_id="path1",
                             request_id=req.request_id, ok=ok, reason=reason, content_hash=digest, dt=0.01, q=q,
                             comb_poses=poses, duration_s=2.5, peak_joint_speed=np.zeros(6), peak_comb_speed=0.05,
                             expected_force_n=1.5)


def event(name: str, trajectory_id: str = "traj1", reason: str = "") -> ArmEvent:
    return ArmEvent(trajectory_id=trajectory_id, event=name, reason=reason)
