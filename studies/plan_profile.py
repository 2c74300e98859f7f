"""Where `plan_stroke`'s time goes, stage by stage, on clicks on the simulated hair.

The frames and clicks are the click study's (`click_study.py`: the still simulated person from each
view, clicks drawn on the true hair mask, paths traced by "image" and "straight"); every path is
planned from HOME as the trajectory service plans a click, with one `ReadyCache` for the whole run
(`--fresh-ready`: a new one per click, as the click study plans). Printed per outcome (ok / refused):
wall and CPU time per plan, and each `PlanProfile` stage's wall and CPU ms per plan (p50 / p95)
and share of the CPU total; with the load average: on a shared machine wall time is CPU time
plus waiting for a core.

    python -m studies.plan_profile [--clicks 5] [--styles medium-wavy] [--seeds 0]
        [--views left,front,right] [--fresh-ready] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from common.hair_plane import fit_hair_plane, hair_points
from common.jaco import model as jm
from common.jaco.safety_settings import SafetySettings
from services.planner.frame_planner import DepthView, FramePlanner
from services.planner.plan_result import PlanError
from services.trajectory.comb_poses import StrokeGeometry
from services.trajectory.depth_lookup import MissingDepthError
from services.trajectory.ready import ReadyCache
from services.trajectory.stroke_plan import PlannerSettings, StrokePlan, plan_stroke
from sim_world.camera import VIEWS
from studies.click_study import COMB_SPEED_M_S, METHODS, render_views, sample_clicks


def profile_clicks(clicks: int, styles: tuple[str, ...], seeds: tuple[int, ...], views: tuple[str, ...],
                   fresh_ready: bool = False) -> list[tuple[StrokePlan, float, float]]:
    """(plan, wall ms, CPU ms) for every path traced from the clicks, planned from HOME."""
    safety = SafetySettings()
    limits = safety.limits(COMB_SPEED_M_S)
    settings = PlannerSettings(geometry=StrokeGeometry(comb_depth_m=safety.comb_depth_m))
    shared = ReadyCache()
    out = []
    for style in styles:
        for seed in seeds:
            rng = np.random.default_rng(seed)
            for frame in render_views(style, seed, tuple(safety.head_centre), views).values():
                found = fit_hair_plane(hair_points(frame.hair_mask, frame.depth_mm, frame.K, 0.001))
                if found is None:
                    continue
                plane, planner = found, FramePlanner(
                    frame.rgb, frame.hair_mask, DepthView(frame.depth_mm * 0.001, frame.K))
                for click in sample_clicks(frame.hair_mask, clicks, rng):
                    for method in METHODS:
                        try:
                            pixels = planner.plan((float(click[0]), float(click[1])), method).points
                        except PlanError:
                            continue
                        wall, cpu = time.perf_counter(), time.process_time()
                        try:
                            plan = plan_stroke(pixels, frame.depth_mm, frame.K, frame.T_base_cam, plane, jm.HOME_Q, limits,
                                               settings, ReadyCache() if fresh_ready else shared)
                        except MissingDepthError:
                            continue
                        out.append((plan, (time.perf_counter() - wall) * 1e3, (time.process_time() - cpu) * 1e3))
    return out


def summarise(results: list[tuple[StrokePlan, float, float]]) -> dict[str, dict]:
    """Per outcome: plan count, wall and CPU ms (p50, p95), and per stage ms per plan (p50, p95) and share."""
    summary = {}
    for name, mine in (("ok", [r for r in results if r[0].ok]), ("refused", [r for r in results if not r[0].ok])):
        if not mine:
            continue
        stages = sorted({stage for plan, _, _ in mine for stage in plan.profile.ms})
        per_stage = {stage: np.array([plan.profile.ms.get(stage, 0.0) for plan, _, _ in mine]) for stage in stages}
        cpu = {stage: np.array([plan.profile.cpu_ms.get(stage, 0.0) for plan, _, _ in mine]) for stage in stages}
        total = sum(float(v.sum()) for v in cpu.values())
        summary[name] = {
            "plans": len(mine),
            "wall_ms_p50_p95": [round(float(np.percentile([r[1] for r in mine], p)), 1) for p in (50, 95)],
            "cpu_ms_p50_p95": [round(float(np.percentile([r[2] for r in mine], p)), 1) for p in (50, 95)],
            "stages": {stage: {"ms_p50_p95": [round(float(np.percentile(per_stage[stage], p)), 1) for p in (50, 95)],
                               "cpu_ms_p50_p95": [round(float(np.percentile(cpu[stage], p)), 1) for p in (50, 95)],
                               "cpu_share": round(float(cpu[stage].sum()) / max(total, 1e-9), 3)} for stage in stages},
        }
    return summary


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clicks", type=int, default=5, help="clicks per frame (each traced with both methods)")
    parser.add_argument("--styles", default="medium-wavy")
    parser.add_argument("--seeds", default="0")
    parser.add_argument("--views", default=",".join(VIEWS))
    parser.add_argument("--fresh-ready", action="store_true", help="no ready configuration shared between clicks")
    parser.add_argument("--json", action="store_true", help="one JSON object instead of the table")
    args = parser.parse_args(argv)
    results = profile_clicks(args.clicks, tuple(args.styles.split(",")), tuple(int(s) for s in args.seeds.split(",")),
                             tuple(args.views.split(",")), args.fresh_ready)
    summary = summarise(results)
    load = os.getloadavg()
    if args.json:
        print(json.dumps({"summary": summary, "load_average": load, "cpus": os.cpu_count()}, indent=2))
        return 0
    for name, s in summary.items():
        print(f"{name}: {s['plans']} plans, wall p50/p95 {s['wall_ms_p50_p95']} ms, CPU p50/p95 {s['cpu_ms_p50_p95']} ms")
        print(f"  {'stage':11s} {'wall ms p50 / p95':>19s} {'CPU ms p50 / p95':>19s} {'CPU share':>9s}")
        for stage, v in sorted(s["stages"].items(), key=lambda item: -item[1]["cpu_share"]):
            print(f"  {stage:11s} {v['ms_p50_p95'][0]:8.1f} / {v['ms_p50_p95'][1]:8.1f} {v['cpu_ms_p50_p95'][0]:8.1f} / "
                  f"{v['cpu_ms_p50_p95'][1]:8.1f} {100 * v['cpu_share']:8.1f} %")
    print(f"load average {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} on {os.cpu_count()} CPUs")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
