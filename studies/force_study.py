"""Benchmark: the comb's force on the simulated person, as the sim feels it and as the preview expects it.

For each style (seed 0, person still) and view, clicks are drawn on the hair as in the click study
and traced with `FramePlanner` ("image" and "straight"). Two measures:

- strokes: each path's stroke comb poses (no IK): the sim contact model's peak force
  (sim_world/contact.py) beside the preview's estimate (`expected_force`), split by
  whether any tested tip reached the skin (then the sim's force is far above what the camera's
  surface predicts);
- plans: the paths that give an ok trajectory from HOME under `SafetySettings` (with `comb_depth_m`
  as given, and without the skull keep-out if asked): the sim's peak force along the whole executed trajectory, the transit from HOME
  (before the top of the approach line) apart from the stroke (approach, stroke, retreat).

Not a test: it renders and plans for minutes.

    python -m studies.force_study [--styles medium-wavy] [--clicks 8] [--comb-depth 0.01] [--no-skull]
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from common.hair_plane import fit_hair_plane, hair_points
from common.jaco import model as jm
from common.jaco.safety_settings import SafetySettings
from services.planner.frame_planner import DepthView, FramePlanner
from services.planner.plan_result import PlanError
from services.trajectory.comb_poses import StrokeGeometry
from services.trajectory.depth_lookup import MissingDepthError
from services.trajectory.expected_force import expected_force
from services.trajectory.stroke_plan import PlannerSettings, plan_stroke
from sim_world.camera import VIEWS
from sim_world.clicks import sample_clicks
from sim_world.contact import ContactModel
from studies.click_study import COMB_SPEED_M_S, METHODS

_REACH_M = 0.4  # beyond this from the head centre the comb touches nothing (sim_arm.WorldContact)


def study_style(style: str, clicks: int, comb_depth_m: float, skull: bool = True) -> dict:
    from sim_world.settings import SimSettings, build_world

    world = build_world(SimSettings(style=style, motion=0.0))
    model, T_head = ContactModel(world.head, world.hair_layer()), world.head_pose(0.0)
    safety = SafetySettings(comb_depth_m=comb_depth_m, skull_keep_out=skull)
    settings = PlannerSettings(geometry=StrokeGeometry(comb_depth_m=comb_depth_m))

    def sim_n(T: np.ndarray):
        return model.force(T, T_head) if np.linalg.norm(T[:3, 3] - T_head[:3, 3]) < _REACH_M else None

    in_hair, on_skin, plans = [], [], []
    for view in VIEWS:
        frame = world.render(view, 0.0)
        plane = fit_hair_plane(hair_points(frame.hair_mask, frame.depth_mm, frame.K, 0.001))
        planner = FramePlanner(frame.rgb, frame.hair_mask, DepthView(frame.depth_mm * 0.001, frame.K))
        for click in sample_clicks(frame.hair_mask, clicks, np.random.default_rng(1)):
            for method in METHODS:
                try:
                    pixels = planner.plan((float(click[0]), float(click[1])), method).points
                    plan = plan_stroke(pixels, frame.depth_mm, frame.K, frame.T_base_cam, plane, jm.HOME_Q,
                                       safety.limits(COMB_SPEED_M_S), settings)
                except (PlanError, MissingDepthError):
                    continue
                stroke = plan.comb.poses[plan.comb.stroke]
                contacts = [c for c in map(sim_n, stroke) if c is not None]
                sim = max((c.force_n for c in contacts), default=0.0)
                estimate = expected_force(stroke, frame.depth_mm, frame.K, frame.T_base_cam).peak_n
                (on_skin if any(c.scalp_depth_m > 0 for c in contacts) else in_hair).append((sim, estimate))
                if plan.ok:
                    T = jm.forward_kinematics(plan.trajectory.q, settings.tool)
                    force = np.array([c.force_n if c is not None else 0.0 for c in map(sim_n, T)])
                    top = int(np.argmin(np.linalg.norm(T[:, :3, 3] - plan.comb.poses[0, :3, 3], axis=1)))
                    plans.append((float(force[:top].max(initial=0.0)), float(force[top:].max()), estimate))
    hair, skin, ok = np.array(in_hair).reshape(-1, 2), np.array(on_skin).reshape(-1, 2), np.array(plans).reshape(-1, 3)
    error = hair[:, 1] - hair[:, 0]
    return {
        "strokes_in_hair": len(hair),
        "estimate_error_n": {"median": _r(np.median(error)), "median_abs": _r(np.median(np.abs(error))),
                             "min": _r(error.min(initial=0)), "max": _r(error.max(initial=0)),
                             "within_0.5": int(np.sum(np.abs(error) <= 0.5))},
        "strokes_on_skin": [[_r(s), _r(e)] for s, e in skin],  # (sim, estimate) N
        "ok_plans": len(ok),
        "ok_stroke_peak_n": {"median": _r(np.median(ok[:, 1])) if len(ok) else None, "max": _r(ok[:, 1].max(initial=0))},
        "ok_transit_peak_n_max": _r(ok[:, 0].max(initial=0)),
        "ok_over_5n": int(np.sum(ok[:, :2].max(axis=1) > 5.0)),
    }


def _r(value: float) -> float:
    return round(float(value), 2)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--styles", default="medium-wavy", help="comma-separated LENGTH-CURL styles")
    parser.add_argument("--clicks", type=int, default=8, help="clicks per view (each traced with both methods)")
    parser.add_argument("--comb-depth", type=float, default=SafetySettings().comb_depth_m, help="m below the hair surface")
    parser.add_argument("--no-skull", action="store_true", help="plan without the comb's skull keep-out")
    args = parser.parse_args(argv)
    result = {style: study_style(style, args.clicks, args.comb_depth, not args.no_skull) for style in args.styles.split(",")}
    print(json.dumps({"comb_depth_m": args.comb_depth, "skull": not args.no_skull, "styles": result}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
