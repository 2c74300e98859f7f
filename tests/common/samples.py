"""One valid instance of every message, for round-trip and fuzz tests."""

from __future__ import annotations

import numpy as np

from common import messages as m
from common.topics import TOPICS


def _pose(x: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, 0.1, 0.3)
    return T


def samples() -> dict[str, m.Message]:
    rng = np.random.default_rng(7)
    h, w = 48, 64
    mask = (rng.random((h, w)) > 0.5).astype(np.uint8)
    q = rng.uniform(0, 6, (30, 6))
    poses = np.stack([_pose(0.4 + 0.01 * i) for i in range(5)])
    frame = dict(frame_stamp_ns=1_700_000_000_000_000_000, frame_seq=41)
    out = {
        "camera/rgbd": m.RgbdFrame(source="sim", K=np.array([[525.0, 0, 32], [0, 525.0, 24], [0, 0, 1]]),
                                   T_base_cam=_pose(0.9), depth_scale=0.001,
                                   rgb=rng.integers(0, 255, (h, w, 3), dtype=np.uint8),
                                   depth=rng.integers(0, 4000, (h, w), dtype=np.uint16)),
        "hair/mask": m.HairMask(**frame, mask=mask, probability=(mask * 230).astype(np.uint8), face=1 - mask, face_ok=True, plane_ok=True,
                                plane_point=np.array([0.0, -0.05, 0.8]), plane_normal=np.array([0.0, 0.0, -1.0]),
                                infer_ms=12.5, refine_ms=2.0),
        "head/estimate": m.HeadEstimate(**frame, ok=True, centre_m=np.array([0.42, 0.05, 0.55]), motion=_pose(0.02),
                                        matched=540, rms_m=0.002),
        "path/request": m.PathRequest(request_id="r1", x=320.0, y=100.5, method="straight", flip=True, straightness=0.4),
        "path/candidate": m.PathCandidate(**frame, request_id="r1", path_id="p1", ok=True, method="image",
                                          params={"step_px": 6.0}, points=rng.uniform(0, 400, (17, 2)).astype(np.float32),
                                          stop_reason="left the hair", compute_ms=1.2),
        "arm/trajectory": m.TrajectoryPreview(**frame, trajectory_id="t1", path_id="p1", request_id="r1", ok=True,
                                              content_hash=m.trajectory_hash("t1", 0.01, q, poses), dt=0.01, q=q,
                                              comb_poses=poses, duration_s=0.3, peak_joint_speed=np.full(6, 0.2),
                                              peak_comb_speed=0.05, expected_force_n=2.0, unreachable=["3: out of reach"]),
        "arm/decision": m.Decision(trajectory_id="t1", content_hash="ab" * 32, accept=True, source="ui"),
        "arm/stop": m.Stop(reason="user pressed STOP", source="ui"),
        "arm/state": m.ArmState(backend="sim", q=q[0], dq=np.zeros(6), force_n=1.5, status="moving",
                                trajectory_id="t1", progress=0.5),
        "arm/event": m.ArmEvent(trajectory_id="t1", event="stopped", reason="force 6.1 N over the 5 N limit"),
        "ui/heartbeat": m.Heartbeat(source="ui", trajectory_id="t1"),
        "ui/settings": m.UserSettings(force_limit_n=4.0, comb_speed_m_s=0.08, method="straight", straightness=0.5, profile="ada-2"),
        "teach/request": m.TeachRequest(request_id="t3", op="correct", profile="ada-2", frame_id="f1", mask=mask),
        "teach/frame": m.TeachFrame(request_id="t3", frame_id="f1", kind="before_after", rgb=rng.integers(0, 255, (h, w, 3), dtype=np.uint8),
                                    mask=mask, after=1 - mask),
        "teach/state": m.TeachState(profile="ada-2", weights="taught", frames=["f1", "f2"], corrected=["f1"], status="trained",
                                    progress=1.0, iou_before=0.8, iou_after=0.9, can_restore=True, comb_ok=False, message="Trained."),
        "hair/neatness": m.HairNeatness(**frame, score=0.71, cell_px=24, cells=np.array([[-1.0, 0.5], [0.75, 1.0]], np.float32)),
        "path/probes": m.PathProbes(**frame, probe_id="q1", cell_px=20, starts=np.array([[300, 100], [320, 100]], np.float32),
                                    lengths=np.array([2, 3], np.int32),
                                    points=np.array([[300, 100], [301, 110], [320, 100], [321, 110], [322, 120]], np.float32)),
        "path/region": m.PathRegion(**frame, probe_id="q1", cell_px=20, starts=np.array([[300, 100], [320, 100]], np.float32),
                                    state=np.array([1, 2], np.uint8), why=np.array([-1, 0], np.int16), tried=np.array([1, 1], np.uint8),
                                    reasons=["the comb poses are past a joint's limit"], complete=True, plan_ms=180.0),
        "session/request": m.SessionRequest(request_id="r2", session_id="s1", max_strokes=8, last_path_id="p1", last_outcome="done"),
        "session/state": m.SessionState(session_id="s1", strokes_done=1, refused=2, neatness=np.array([0.6, 0.65], np.float32),
                                        combed=0.2, next_x=300.0, next_y=120.0),
        "sim/stroke": m.SimStroke(trajectory_id="t1", poses=poses, times_s=np.linspace(0, 1, 5), width_m=0.06, depth_m=0.01),
        "sim/truth": m.SimTruth(strokes=3, misalignment_deg=27.5, aligned_fraction=0.59),
        "service/stats": m.ServiceStats(service="planner", received={"camera/rgbd": 10.0}, dropped={}, published={"path/candidate": 2.0}),
    }
    assert set(out) == set(TOPICS), "add a sample for every topic"
    return out
