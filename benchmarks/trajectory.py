"""Benchmark: a 100-point pixel path to a timed, validated trajectory, beside pytorch-kinematics' IK.

The scene is the shared default (head at `DEFAULT_CENTRE_M` of sim_world/head.py,
"right" camera view, a sphere of radius 0.09 m); the stroke runs down the right side of the
head. The arm starts where it would after positioning above the stroke (the approach pose's IK
solution, computed before timing), so the timed run is the common case: one IK pass, no
fallback search over seeds.

The peer is `pk.PseudoInverseIK` solving the same target poses as one batch, after a warm-up call
(its first call is ~7x slower): once with its default settings plus the 10 random restarts it
requires, once with the faster settings the field notes measured (max_iterations=50,
early_stopping_any_converged=True, lr=0.2). It solves each pose from random restarts, so it gives
no continuity between neighbouring poses; the comparison is of speed only.

    python -m benchmarks.trajectory      # prints the result as JSON
"""

from __future__ import annotations

import json
import time

import numpy as np

from common.jaco import model as jm
from common.jaco.inverse_kinematics import solve_path
from common.jaco.limits import HeadKeepOut, SafetyLimits, workspace_around
from services.trajectory.stroke_plan import PlannerSettings, plan_stroke
from sim_world import sphere_scene as hs

RIGHT_SIDE_STROKE = ((0.3, -0.7, 0.6), (-0.1, -0.95, -0.2))  # from/to directions from the head centre


def _median_ms(run, repeats: int) -> tuple[float, float]:
    """(median, 90th percentile) wall time of run() in ms."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        times.append((time.perf_counter() - start) * 1e3)
    return float(np.median(times)), float(np.percentile(times, 90))


def bench_trajectory(points: int = 100, repeats: int = 20) -> dict:
    """Time pixel path -> validated trajectory (ours) and batch IK on the same targets (peer)."""
    import pytorch_kinematics as pk
    import torch

    from common.jaco.urdf import pk_chain

    T_base_cam = hs.camera_pose("right")
    depth = hs.render_sphere_depth(T_base_cam)
    pixels = hs.project(hs.arc_on_sphere(*RIGHT_SIDE_STROKE, points), T_base_cam)
    plane = hs.sphere_hair_plane(depth)
    settings = PlannerSettings()
    low, high = workspace_around(hs.HEAD_CENTRE_M, 0.4)
    keep_out = HeadKeepOut(hs.HEAD_CENTRE_M, hs.HEAD_RADIUS_M, settings.geometry.comb_depth_m + 0.005)
    safety = SafetyLimits(workspace_min=low, workspace_max=high, head=keep_out, comb_speed_m_s=settings.timing.comb_speed_m_s)
    setup = plan_stroke(pixels, depth, hs.KINECT_K, T_base_cam, plane, jm.HOME_Q, safety, settings)
    q_start = setup.ik.q[0]

    def ours():
        return plan_stroke(pixels, depth, hs.KINECT_K, T_base_cam, plane, q_start, safety, settings)

    plan = ours()
    plan_ms, plan_p90 = _median_ms(ours, repeats)
    targets = plan.comb.poses
    ik_ms, _ = _median_ms(lambda: solve_path(targets, q_start, settings.tool, settings.joints, settings.ik), repeats)

    chain = pk_chain(settings.tool).to(dtype=torch.float32)  # its IK samples restarts in float32
    limits = torch.tensor(chain.get_joint_limits(), dtype=torch.float32).T
    goal = pk.Transform3d(matrix=torch.tensor(targets, dtype=torch.float32))
    peers = {}
    for name, options in (("default", {}), ("field_notes", {"max_iterations": 50, "early_stopping_any_converged": True, "lr": 0.2})):
        peer = pk.PseudoInverseIK(chain, num_retries=10, joint_limits=limits, **options)
        peer.solve(goal)  # warm-up
        peer_ms, _ = _median_ms(lambda: peer.solve(goal), 3)
        peers[f"pk_ik_{name}_ms_median"] = round(peer_ms, 1)
        peers[f"pk_ik_{name}_converged_fraction"] = round(peer.solve(goal).converged_any.float().mean().item(), 3)
    trajectory = plan.trajectory
    return {
        "path_points": points,
        "target_poses": int(len(targets)),
        "plan_ok": plan.ok,
        "plan_ms_median": round(plan_ms, 1),
        "plan_ms_p90": round(plan_p90, 1),
        "ik_ms_median": round(ik_ms, 1),
        **peers,
        "trajectory_duration_s": round(trajectory.duration, 2) if trajectory else None,
        "trajectory_samples": int(len(trajectory.q)) if trajectory else 0,
        "peak_comb_speed_m_s": round(trajectory.peak_comb_speed, 4) if trajectory else None,
        "target_ms": 50,
        "torch_threads": torch.get_num_threads(),
    }


def bench_command(args) -> dict:
    """Entry point for benchmarks.cli's BENCHES table (`hairbot bench trajectory`): one row per figure."""
    result = bench_trajectory()
    return {"rows": [{"figure": k, "value": v} for k, v in result.items()], "result": result}


if __name__ == "__main__":
    print(json.dumps(bench_trajectory(), indent=2))
