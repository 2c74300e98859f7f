"""`hairbot placement`: where to put the arm relative to the chair for the most reachable hair.

The arm reaches only part of a head, and where it stands decides how much: with the person and
the keep-outs moved together, 10 cm changed the runnable starts of the default scene from 6/16 to
9/16 (farther) or 0/16 (15 cm sideways) (issue 26). A placement is given here as where the
person's head centre sits in the arm's base frame: the default `[safety] head_x/y/z_m` moved by
each offset of a grid. For each, the simulated person (still, one style) is rendered from the
left and right views, with the keep-outs, the workspace box and the speed zone around the moved
head, and every start of the can-start region's grid (`start_grid.probe_paths`: one per cell of
hair off the face, with the path a click there gets) is planned from HOME as the trajectory
service plans a click, with every check. Per placement and view: the share of the hair (off the
face) in cells whose stroke the arm can run, the region's coverage measure
(`hairbot bench region`), the probes that passed, and why most of the others failed. Ranked by the two views' mean, best
first; the default placement is marked. Set the best row's head_x/y/z_m in [safety] after
moving the arm (or the chair) so that the head is there.

    hairbot placement [--x-cm=-10,0,10] [--y-cm=-10,0,10] [--z-cm=0] [--style medium-wavy]
        [--views left,right] [--cell-px 20] [--start home|ready] [--jobs 2] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass

import numpy as np

from common.hair_plane import fit_hair_plane, hair_points
from common.jaco import model as jm
from common.jaco.limits import FaceKeepOut
from common.jaco.safety_settings import SafetySettings
from services.planner.frame_planner import DEFAULT_MAX_STROKE_M, DepthView, FramePlanner
from services.planner.start_grid import probe_paths
from services.segmenter.face_region import face_region
from services.trajectory.comb_poses import StrokeGeometry
from services.trajectory.depth_lookup import MissingDepthError
from services.trajectory.ready import ready_configuration
from services.trajectory.stroke_plan import PlannerSettings, fallback_seeds, plan_stroke
from studies.click_study import COMB_SPEED_M_S, describe, render_views

DEFAULT_CELL_PX = 20  # the can-start region's cell (RegionSettings.cell_px)


@dataclass(frozen=True)
class ViewReach:
    """One placement seen from one view: hair share in cells the arm can comb from, and the probes."""

    offset_cm: tuple[float, float, float]
    view: str
    coverage: float  # share of the hair pixels off the face that lie in cells whose probe passed
    ok: int
    probed: int
    refusals: dict[str, int]  # why the others failed (click_study.describe), most frequent first


def cell_coverage(usable: np.ndarray, starts: np.ndarray, passed: np.ndarray, cell_px: int) -> float:
    """Share of `usable` (H, W) pixels in the cells of the `starts` (N, 2) (x, y) whose `passed` (N,) is set."""
    total = int(usable.sum())
    if total == 0:
        return 0.0
    ok_cells = np.zeros((-(-usable.shape[0] // cell_px), -(-usable.shape[1] // cell_px)), dtype=bool)
    for x, y in np.asarray(starts, dtype=np.float64).reshape(-1, 2)[np.asarray(passed, dtype=bool)]:
        ok_cells[int(y) // cell_px, int(x) // cell_px] = True
    rows, cols = np.nonzero(usable)
    inside = ok_cells[rows // cell_px, cols // cell_px]
    return float(inside.sum()) / total


def view_reach(offset_cm: tuple[float, float, float], view: str, style: str = "medium-wavy",
               cell_px: int = DEFAULT_CELL_PX, start: str = "home") -> ViewReach:
    """Plan every region probe of one view with the head moved by `offset_cm` (x, y, z) from the default."""
    base = SafetySettings()
    centre = base.head_centre + np.asarray(offset_cm, dtype=np.float64) / 100.0
    safety = SafetySettings(head_x_m=float(centre[0]), head_y_m=float(centre[1]), head_z_m=float(centre[2]))
    limits = safety.limits(COMB_SPEED_M_S)
    settings = PlannerSettings(geometry=StrokeGeometry(comb_depth_m=safety.comb_depth_m))
    frame = render_views(style, 0, tuple(centre), (view,))[view]
    face = face_region(frame.depth_mm, frame.K, frame.T_base_cam, FaceKeepOut.of_head(centre), frame.hair_mask)
    plane = fit_hair_plane(hair_points(frame.hair_mask, frame.depth_mm, frame.K, 0.001))
    planner = FramePlanner(frame.rgb, frame.hair_mask, DepthView(frame.depth_mm.astype(np.float32) * 0.001, frame.K),
                           max_stroke_m=DEFAULT_MAX_STROKE_M, face=face)
    starts, paths = probe_paths(planner, cell_px)
    q_start = jm.HOME_Q
    if start == "ready" and plane is not None:
        seeds = np.vstack([jm.HOME_Q, fallback_seeds(settings.fallback_seeds, settings.joints)])
        q_start = ready_configuration(plane.in_base(frame.T_base_cam)[1], jm.HOME_Q, limits, seeds, settings.tool,
                                      settings.ik, settings.timing)
    passed = np.zeros(len(paths), dtype=bool)
    refusals: Counter[str] = Counter()
    if plane is None or q_start is None:
        refusals["no hair plane" if plane is None else "no ready pose"] = len(paths)
    else:
        for k, pixels in enumerate(paths):
            try:
                plan = plan_stroke(pixels, frame.depth_mm, frame.K, frame.T_base_cam, plane, q_start, limits, settings)
            except MissingDepthError:
                refusals["depth"] += 1
                continue
            passed[k] = plan.ok
            refusals.update([] if plan.ok else [describe(plan)])
    usable = planner.mask & ~face
    return ViewReach(tuple(float(v) for v in offset_cm), view, cell_coverage(usable, starts, passed, cell_px),
                     int(passed.sum()), len(paths), dict(refusals.most_common()))


def _task(args: tuple) -> ViewReach:
    return view_reach(*args)


def study(offsets_cm: list[tuple[float, float, float]], views: tuple[str, ...], style: str, cell_px: int,
          start: str, jobs: int) -> list[dict]:
    """One row per placement: its views' reach and their mean coverage, best first."""
    tasks = [(offset, view, style, cell_px, start) for offset in offsets_cm for view in views]
    if jobs > 1:
        with ProcessPoolExecutor(jobs) as pool:
            reached = list(pool.map(_task, tasks))
    else:
        reached = [_task(t) for t in tasks]
    rows = []
    for offset in offsets_cm:
        mine = [r for r in reached if r.offset_cm == tuple(float(v) for v in offset)]
        rows.append({"offset_cm": list(offset), "mean_coverage": float(np.mean([r.coverage for r in mine])),
                     "views": {r.view: {k: v for k, v in asdict(r).items() if k not in ("offset_cm", "view")} for r in mine}})
    return sorted(rows, key=lambda row: -row["mean_coverage"])


def _offsets(text: str) -> list[float]:
    return [float(v) for v in text.split(",") if v.strip()]


def _top(refusals: dict[str, int]) -> str:
    return next((f"{reason} {count}" for reason, count in refusals.items()), "none refused")


def table(rows: list[dict]) -> str:
    """The ranked placements as text, with what to set for the best."""
    default = SafetySettings().head_centre
    views = list(rows[0]["views"]) if rows else []
    lines = ["head offset from the default (cm: x farther from the base, y sideways, z up) | "
             + " | ".join(f"{v}: coverage (ok/probed; most refused for)" for v in views) + " | mean"]
    for row in rows:
        dx, dy, dz = row["offset_cm"]
        mark = "  <- the default" if not any(row["offset_cm"]) else ""
        cells = " | ".join(f"{row['views'][v]['coverage']:.0%} ({row['views'][v]['ok']}/{row['views'][v]['probed']}; "
                           f"{_top(row['views'][v]['refusals'])})" for v in views)
        lines.append(f"{dx:+5.0f} {dy:+5.0f} {dz:+5.0f} | {cells} | {row['mean_coverage']:.0%}{mark}")
    if rows:
        best = default + np.asarray(rows[0]["offset_cm"]) / 100.0
        lines.append(f"best: place the arm so that the head centre is at x {best[0]:.2f}, y {best[1]:.2f}, z {best[2]:.2f} m "
                     f"in its base frame, and set [safety] head_x_m = {best[0]:.2f}, head_y_m = {best[1]:.2f}, head_z_m = {best[2]:.2f}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    offsets = [(x, y, z) for x in _offsets(args.x_cm) for y in _offsets(args.y_cm) for z in _offsets(args.z_cm)]
    if not offsets or args.cell_px < 4 or args.jobs < 1:
        print("hairbot placement: give at least one offset per axis, --cell-px >= 4 and --jobs >= 1")
        return 2
    rows = study(offsets, tuple(args.views.split(",")), args.style, args.cell_px, args.start, args.jobs)
    print(json.dumps(rows, indent=2) if args.json else table(rows))
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("placement", help="where to put the arm for the most reachable hair (simulated)",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--x-cm", default="-10,0,10", help="head offsets along the base's x (farther from the arm), cm; negative ones as --x-cm=-10,0")
    p.add_argument("--y-cm", default="-10,0,10", help="head offsets sideways, cm")
    p.add_argument("--z-cm", default="0", help="head offsets up, cm")
    p.add_argument("--style", default="medium-wavy", help="the simulated hair, LENGTH-CURL")
    p.add_argument("--views", default="left,right")
    p.add_argument("--cell-px", type=int, default=DEFAULT_CELL_PX, help="one probe per cell this many pixels wide")
    p.add_argument("--start", choices=("home", "ready"), default="home", help="the arm's joints when each probe is planned")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="processes")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=run)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m studies.placement")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["placement", *(argv or [])])
    return args.func(args)


if __name__ == "__main__":
    raise SystemExit(main(__import__("sys").argv[1:]))
