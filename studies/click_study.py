"""Benchmark: how often a click on the hair becomes a trajectory the JACO may run, per camera view.

For every (style, seed) the simulated world (sim_world/, person still) is rendered from the
"left", "front" and "right" views. Clicks are drawn uniformly on the ground-truth hair mask, eroded
by `EDGE_MARGIN_PX` (a user aims at hair, not at its outline, where the Kinect has no depth). Each
click is planned as the system would: `FramePlanner` traces the path ("image" and "straight",
default direction), the hair plane is the segmenter's robust fit to the masked depth, and
`plan_stroke` plans from Kinova's HOME position under `SafetySettings().limits(0.05)`, or with
`--start ready` from the view's ready configuration (ready.py: where the arm waits to comb that
side of the head, reached from HOME by a validated move). Those limits include the torso and
skull keep-outs; `--no-body` / `--no-skull` leave them out (as before they were in [safety]).

Printed per view, per style and overall: clicks that gave a path, the share of those that gave
an ok trajectory, the failure reasons (the most frequent IK failure of the plan, or the violated
checks), the wall time of `plan_stroke` (ms) and the ok trajectories' durations (s). Not a test:
it renders ~6 s per view and takes minutes.

    python -m studies.click_study [--clicks 10] [--styles medium-wavy,long-straight]
        [--seeds 0] [--views left,front,right] [--centre X,Y,Z] [--start home|ready]
        [--comb-tilt-deg 0] [--no-body] [--no-skull] [--max-stroke-m 0.15] [--transit-speed 0.12] [--json]
"""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from dataclasses import dataclass

import numpy as np

from common.hair_plane import fit_hair_plane, hair_points
from common.jaco import model as jm
from common.jaco.safety_settings import SafetySettings
from services.planner.frame_planner import DEFAULT_MAX_STROKE_M, DepthView, FramePlanner
from services.planner.plan_result import PlanError
from services.trajectory.comb_poses import StrokeGeometry
from services.trajectory.depth_lookup import MissingDepthError
from services.trajectory.ready import ready_configuration
from services.trajectory.stroke_plan import PlannerSettings, StrokePlan, fallback_seeds, plan_stroke
from sim_world.camera import VIEWS
from sim_world.clicks import EDGE_MARGIN_PX, sample_clicks  # noqa: F401 (the margin: for the docstring and tests)
from sim_world.sim_frame import SimFrame

METHODS = ("image", "straight")
COMB_SPEED_M_S = 0.05


@dataclass(frozen=True)
class ClickOutcome:
    style: str
    view: str
    method: str
    click: tuple[float, float]
    outcome: str  # "ok", "path:<reason>", "depth", "ik:<failure>" or "check:<kinds>"
    plan_ms: float  # plan_stroke wall time; 0 when no path reached it
    path_points: int
    stroke_m: float  # 3D length of the stroke's comb path, 0 when none
    duration_s: float = 0.0  # the ok trajectory's duration (transit, approach, stroke, retreat), else 0


def render_views(style: str, seed: int, centre: tuple[float, float, float], views: tuple[str, ...]) -> dict[str, SimFrame]:
    """One still frame per view of the simulated person with this hair."""
    from sim_world.settings import SimSettings, build_world

    world = build_world(SimSettings(style=style, seed=seed, motion=0.0, head_x_m=centre[0], head_y_m=centre[1], head_z_m=centre[2]))
    return {view: world.render(view, 0.0) for view in views}


def describe(plan: StrokePlan) -> str:
    """A short reason for a plan: ok, the most frequent IK failure, or the violated checks."""
    if plan.ok:
        return "ok"
    if not plan.ik.reachable:
        kind, _ = Counter(r.failure.value for r in plan.ik.failures).most_common(1)[0]
        return f"ik:{kind}"
    return "check:" + "+".join(sorted({v.kind.value for v in plan.violations}))


def study_frame(
    frame: SimFrame, style: str, clicks: np.ndarray, safety: SafetySettings, settings: PlannerSettings,
    start: str = "home", max_stroke_m: float | None = DEFAULT_MAX_STROKE_M,
) -> list[ClickOutcome]:
    """Plan every click of one frame with both methods; one outcome per (click, method).

    start: "home" (Kinova's HOME) or "ready" (the view's ready configuration, reached from HOME;
    every click fails as "no_ready" when there is none).
    """
    plane = fit_hair_plane(hair_points(frame.hair_mask, frame.depth_mm, frame.K, 0.001))
    if plane is None:
        raise ValueError(f"{frame.view}: too few hair pixels with depth to fit the hair plane")
    limits = safety.limits(COMB_SPEED_M_S)
    q_start = jm.HOME_Q
    if start == "ready":
        seeds = np.vstack([jm.HOME_Q, fallback_seeds(settings.fallback_seeds, settings.joints)])
        q_start = ready_configuration(plane.in_base(frame.T_base_cam)[1], jm.HOME_Q, limits, seeds, settings.tool, settings.ik, settings.timing)
        if q_start is None:
            return [ClickOutcome(style, frame.view, m, (float(c[0]), float(c[1])), "no_ready", 0.0, 0, 0.0) for c in clicks for m in METHODS]
    depth = DepthView(frame.depth_mm.astype(np.float32) * 0.001, frame.K)
    planner = FramePlanner(frame.rgb, frame.hair_mask, depth, max_stroke_m=max_stroke_m)
    outcomes = []
    for click in clicks:
        xy = (float(click[0]), float(click[1]))
        for method in METHODS:
            try:
                pixels = planner.plan(xy, method).points
            except PlanError as exc:
                outcomes.append(ClickOutcome(style, frame.view, method, xy, f"path:{exc.reason}", 0.0, 0, 0.0))
                continue
            began = time.perf_counter()
            try:
                plan = plan_stroke(pixels, frame.depth_mm, frame.K, frame.T_base_cam, plane, q_start, limits, settings)
            except MissingDepthError:
                outcomes.append(ClickOutcome(style, frame.view, method, xy, "depth", 0.0, len(pixels), 0.0))
                continue
            ms = (time.perf_counter() - began) * 1e3
            tips = plan.comb.poses[plan.comb.stroke, :3, 3]
            length = float(np.sum(np.linalg.norm(np.diff(tips, axis=0), axis=1)))
            duration = plan.trajectory.duration if plan.ok else 0.0
            outcomes.append(ClickOutcome(style, frame.view, method, xy, describe(plan), ms, len(pixels), length, duration))
    return outcomes


def summarise(outcomes: list[ClickOutcome]) -> dict[str, dict]:
    """Per view, per style and overall: paths planned, ok rate among them, reasons, plan time (ms,
    all plans and ok ones), the median stroke length (m) of ok and failed plans, and the median and
    longest duration (s) of the ok trajectories."""
    groups = {view: [o for o in outcomes if o.view == view] for view in sorted({o.view for o in outcomes})}
    groups |= {style: [o for o in outcomes if o.style == style] for style in sorted({o.style for o in outcomes})}
    groups["all"] = outcomes
    summary = {}
    for name, mine in groups.items():
        planned = [o for o in mine if not o.outcome.startswith("path:")]
        ok = [o for o in planned if o.outcome == "ok"]
        ms = np.array([o.plan_ms for o in planned if o.plan_ms > 0] or [np.nan])
        summary[name] = {
            "clicks_x_methods": len(mine),
            "paths": len(planned),
            "ok": len(ok),
            "ok_rate": round(len(ok) / max(len(planned), 1), 3),
            "reasons": dict(Counter(o.outcome for o in mine if o.outcome != "ok").most_common()),
            "plan_ms_median": round(float(np.nanmedian(ms)), 1),
            "plan_ms_p90": round(float(np.nanpercentile(ms, 90)), 1),
            "plan_ms_max": round(float(np.nanmax(ms)), 1),
            "plan_ms_median_ok": round(float(np.median([o.plan_ms for o in ok])), 1) if ok else None,
            "stroke_m_median_ok": round(float(np.median([o.stroke_m for o in ok])), 3) if ok else None,
            "duration_s_median_ok": round(float(np.median([o.duration_s for o in ok])), 1) if ok else None,
            "duration_s_max_ok": round(float(np.max([o.duration_s for o in ok])), 1) if ok else None,
            "stroke_m_median_failed": round(float(np.median([o.stroke_m for o in planned if o.outcome != "ok"] or [np.nan])), 3),
        }
    return summary


def run_study(
    clicks: int, styles: tuple[str, ...], seeds: tuple[int, ...], views: tuple[str, ...],
    centre: tuple[float, float, float], start: str = "home", comb_tilt_rad: float = 0.0, body: bool = True,
    skull: bool = True, max_stroke_m: float | None = DEFAULT_MAX_STROKE_M,
    transit_speed_m_s: float = SafetySettings().transit_speed_m_s,
) -> list[ClickOutcome]:
    """Every (style, seed, view) frame with `clicks` clicks each; the safety settings follow `centre`,
    with or without the torso (`body`) and skull keep-outs."""
    safety = SafetySettings(head_x_m=centre[0], head_y_m=centre[1], head_z_m=centre[2], body_keep_out=body,
                            skull_keep_out=skull, transit_speed_m_s=transit_speed_m_s)
    settings = PlannerSettings(tool=jm.comb_tool(tilt_rad=comb_tilt_rad), geometry=StrokeGeometry(comb_depth_m=safety.comb_depth_m))
    outcomes = []
    for style in styles:
        for seed in seeds:
            rng = np.random.default_rng(seed)
            for frame in render_views(style, seed, centre, views).values():
                clicked = sample_clicks(frame.hair_mask, clicks, rng)
                outcomes += study_frame(frame, style, clicked, safety, settings, start, max_stroke_m)
    return outcomes


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clicks", type=int, default=10, help="clicks per frame (each planned with both methods)")
    parser.add_argument("--styles", default="medium-wavy,long-straight", help="comma-separated LENGTH-CURL styles")
    parser.add_argument("--seeds", default="0", help="comma-separated world seeds")
    parser.add_argument("--views", default=",".join(VIEWS))
    parser.add_argument("--centre", default=None, help="head centre x,y,z in the base frame, m (default: the sim's)")
    parser.add_argument("--start", choices=("home", "ready"), default="home", help="the arm's joints when the click comes")
    parser.add_argument("--comb-tilt-deg", type=float, default=0.0, help="common.jaco.model.comb_tool's tilt of the handle")
    parser.add_argument("--no-body", action="store_true", help="validate without the torso keep-out")
    parser.add_argument("--no-skull", action="store_true", help="validate without the comb's skull keep-out")
    parser.add_argument("--transit-speed", type=float, default=SafetySettings().transit_speed_m_s,
                        help="[safety] transit_speed_m_s: the comb's speed limit away from the head (0.05: the comb speed everywhere)")
    parser.add_argument("--max-stroke-m", type=float, default=DEFAULT_MAX_STROKE_M,
                        help="the planner's stroke length cap on the hair (0: none, as before it existed)")
    parser.add_argument("--json", action="store_true", help="print every outcome as JSON too")
    args = parser.parse_args(argv)
    centre = tuple(float(v) for v in args.centre.split(",")) if args.centre else tuple(SafetySettings().head_centre)
    began = time.perf_counter()
    outcomes = run_study(args.clicks, tuple(args.styles.split(",")), tuple(int(s) for s in args.seeds.split(",")),
                         tuple(args.views.split(",")), centre, args.start, np.radians(args.comb_tilt_deg),
                         not args.no_body, not args.no_skull, args.max_stroke_m or None, args.transit_speed)
    result = {"centre_m": list(centre), "start": args.start, "comb_tilt_deg": args.comb_tilt_deg,
              "body": not args.no_body, "skull": not args.no_skull, "max_stroke_m": args.max_stroke_m,
              "transit_speed_m_s": args.transit_speed,
              "summary": summarise(outcomes), "wall_s": round(time.perf_counter() - began, 1)}
    if args.json:
        result["outcomes"] = [o.__dict__ for o in outcomes]
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
