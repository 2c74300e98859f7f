"""Which typical strokes the arm can comb for a given head position: the whole planner, per stroke.

Each stroke is a 100-point great-circle arc on a head sphere (radius 0.09 m), seen by the camera
view named first in its label, planned from Kinova's HOME position with the hair plane fitted to
that view (the paper's single plane per view), and validated with a workspace box of +-0.45 m
around the head and the head as a keep-out sphere.

    python -m studies.reachability [--centre X,Y,Z] [--comb side|axial]
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from common.jaco import model as jm
from common.jaco.limits import HeadKeepOut, SafetyLimits, workspace_around
from services.trajectory.stroke_plan import PlannerSettings, plan_stroke
from sim_world import sphere_scene as hs

# label -> (from, to) directions from the head centre; the label's first word is the camera view.
STROKES = {
    "left side": ((0.3, 0.7, 0.6), (-0.1, 0.95, -0.2)),
    "right side": ((0.3, -0.7, 0.6), (-0.1, -0.95, -0.2)),
    "front crown": ((0.6, 0.3, 0.7), (0.9, 0.3, 0.1)),
    "left top": ((0.2, 0.6, 0.77), (-0.5, 0.6, 0.6)),
    "left back": ((-0.4, 0.8, 0.45), (-0.7, 0.6, -0.2)),
    "right back": ((-0.4, -0.8, 0.45), (-0.7, -0.6, -0.2)),
}


def axial_comb(offset_m: float = 0.12) -> jm.Tool:
    """A comb pointing straight out of the hand: teeth along end-effector z, `offset_m` out."""
    matrix = np.eye(4)
    matrix[2, 3] = offset_m
    return jm.Tool("comb", matrix)


def reachability(centre: np.ndarray, tool: jm.Tool | None = None) -> dict[str, str]:
    """Outcome per stroke: "ok <duration>", "<n>/<poses> unreachable" or the violated checks."""
    settings = PlannerSettings(tool=tool or jm.comb_tool())
    low, high = workspace_around(centre, 0.45)
    keep_out = HeadKeepOut(centre, hs.HEAD_RADIUS_M, settings.geometry.comb_depth_m + 0.005)
    safety = SafetyLimits(workspace_min=low, workspace_max=high, head=keep_out, max_duration_s=120.0)
    outcome = {}
    for label, (start, end) in STROKES.items():
        T_base_cam = hs.camera_pose(label.split()[0], centre)
        depth = hs.render_sphere_depth(T_base_cam, centre=centre)
        pixels = hs.project(hs.arc_on_sphere(start, end, 100, centre=centre), T_base_cam)
        plane = hs.sphere_hair_plane(depth)
        plan = plan_stroke(pixels, depth, hs.KINECT_K, T_base_cam, plane, jm.HOME_Q, safety, settings)
        if plan.ok:
            outcome[label] = f"ok {plan.trajectory.duration:.0f} s"
        elif not plan.ik.reachable:
            outcome[label] = f"{len(plan.ik.failures)}/{len(plan.comb.poses)} poses unreachable"
        else:
            outcome[label] = ", ".join(sorted({v.kind.value for v in plan.violations}))
    return outcome


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default = ",".join(f"{v:.2f}" for v in hs.HEAD_CENTRE_M)
    parser.add_argument("--centre", default=default, help="head centre x,y,z in the base frame, m")
    parser.add_argument("--comb", choices=("side", "axial"), default="side", help="side: comb_tool(); axial: teeth along the hand")
    args = parser.parse_args()
    centre = np.array([float(v) for v in args.centre.split(",")])
    tool = jm.comb_tool() if args.comb == "side" else axial_comb()
    print(json.dumps({"centre_m": centre.tolist(), "comb": args.comb, "strokes": reachability(centre, tool)}, indent=2))


if __name__ == "__main__":
    main()
