"""Why clicks inside the can-start region fail (issue 26 asks >= 90 % of them to pass).

The region's probes are planned on one frame of the swaying simulated person (the default scene),
and a click in a yes cell is planned later, from the probe's start, on a newer frame: its path is
traced again and planned on that frame's depth and hair plane. Here, per view, the probes of the
`--at` frame (`start_grid.probe_paths`, `--cell` px, planned as the trajectory service plans them:
from HOME, [safety] defaults at 5 cm/s, the first branch that passes), then each yes cell's start
on the frames `--later` seconds after: whether it passes, and for those that fail, whether the
probe's own path passes on the later frame (then the newer path is what failed) and whether the
newer path passes on the probe's frame (then the frame is); and how many of all the clicks the
probe's own path, planned on the later frame, would pass, alone and with the newer path as the
other try. The ground-truth hair mask stands in
for the segmenter's; there is no face mask (the face keep-out still holds).

    python -m studies.region_truth [--views left,right] [--at 2.0] [--later 1,3,5] [--cell 20] [--json]
"""

from __future__ import annotations

import argparse
import json
from collections import Counter

import numpy as np

from common.hair_plane import fit_hair_plane, hair_points
from common.jaco import model as jm
from common.jaco.safety_settings import SafetySettings
from services.planner.frame_planner import DEFAULT_MAX_STROKE_M, DepthView, FramePlanner
from services.planner.plan_result import PlanError
from services.planner.start_grid import probe_paths
from services.trajectory.comb_poses import StrokeGeometry
from services.trajectory.depth_lookup import MissingDepthError
from services.trajectory.stroke_plan import PlannerSettings, plan_stroke
from studies.click_study import describe

COMB_SPEED_M_S = 0.05


class Frame:
    """One rendered frame as the services see it: its planner, hair plane and depth."""

    def __init__(self, sim) -> None:
        self.sim = sim
        self.plane = fit_hair_plane(hair_points(sim.hair_mask, sim.depth_mm, sim.K, 0.001))
        depth = DepthView(sim.depth_mm.astype(np.float32) * 0.001, sim.K, sim.T_base_cam)
        self.planner = FramePlanner(sim.rgb, sim.hair_mask, depth, max_stroke_m=DEFAULT_MAX_STROKE_M)

    def path(self, start) -> np.ndarray | None:
        try:
            return np.asarray(self.planner.plan((float(start[0]), float(start[1])), "image").points, np.float64)
        except PlanError:
            return None

    def verdict(self, pixels: np.ndarray | None, limits, settings: PlannerSettings) -> str:
        if pixels is None:
            return "no_path"
        try:
            plan = plan_stroke(pixels, self.sim.depth_mm, self.sim.K, self.sim.T_base_cam, self.plane, jm.HOME_Q, limits, settings)
        except MissingDepthError:
            return "no_depth"
        return describe(plan)


def study(views: tuple[str, ...], at_s: float, later_s: tuple[float, ...], cell_px: int) -> dict:
    from sim_world.settings import SimSettings, build_world

    world = build_world(SimSettings())
    safety = SafetySettings()
    limits = safety.limits(COMB_SPEED_M_S)
    settings = PlannerSettings(geometry=StrokeGeometry(comb_depth_m=safety.comb_depth_m), more_branches=0)
    out = {}
    for view in views:
        first = Frame(world.render(view, at_s))
        starts, paths = probe_paths(first.planner, cell_px)
        verdicts = [first.verdict(p, limits, settings) for p in paths]
        yes = [k for k, v in enumerate(verdicts) if v == "ok"]
        rows = []
        for dt in later_s:
            later = Frame(world.render(view, at_s + dt))
            for k in yes:
                newer = later.path(starts[k])
                row = {"later_s": dt, "start": starts[k].tolist(), "click": later.verdict(newer, limits, settings),
                       "probe_path_on_later_frame": later.verdict(paths[k], limits, settings)}
                if row["click"] != "ok":
                    row["newer_path_on_probe_frame"] = first.verdict(newer, limits, settings)
                rows.append(row)
        failed = [r for r in rows if r["click"] != "ok"]
        out[view] = {
            "probes": len(paths), "yes": len(yes), "probe_refusals": dict(Counter(v for v in verdicts if v != "ok")),
            "clicks": len(rows), "clicks_ok": len(rows) - len(failed),
            "click_failures": dict(Counter(r["click"] for r in failed)),
            "of_those_the_probe_path_passes_later": sum(r["probe_path_on_later_frame"] == "ok" for r in failed),
            "of_those_the_newer_path_passes_on_the_probe_frame": sum(r["newer_path_on_probe_frame"] == "ok" for r in failed),
            "the_probe_path_later_ok": sum(r["probe_path_on_later_frame"] == "ok" for r in rows),
            "either_ok": sum("ok" in (r["click"], r["probe_path_on_later_frame"]) for r in rows),
            "failed": failed,
        }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--views", default="left,right")
    parser.add_argument("--at", type=float, default=2.0, help="s: the probes' frame")
    parser.add_argument("--later", default="1,3,5", help="s after it: the clicks' frames")
    parser.add_argument("--cell", type=int, default=20, help="px: the region's cells")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    result = study(tuple(args.views.split(",")), args.at, tuple(float(x) for x in args.later.split(",")), args.cell)
    if args.json:
        print(json.dumps(result, indent=2))
        return
    for view, r in result.items():
        share = r["clicks_ok"] / r["clicks"] if r["clicks"] else float("nan")
        print(f"{view}: {r['yes']} of {r['probes']} probes yes; clicks at their starts later: {r['clicks_ok']}/{r['clicks']} ok ({share:.0%})")
        print(f"  failures {r['click_failures']}; the probe's path passes on the later frame for "
              f"{r['of_those_the_probe_path_passes_later']}, the newer path on the probe's frame for "
              f"{r['of_those_the_newer_path_passes_on_the_probe_frame']}")
        print(f"  the probe's own path on the later frames: {r['the_probe_path_later_ok']}/{r['clicks']} ok; "
              f"either path: {r['either_ok']}/{r['clicks']}")
        print(f"  probe refusals {r['probe_refusals']}")


if __name__ == "__main__":
    main()
