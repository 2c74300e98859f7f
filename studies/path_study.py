"""`hairbot eval-paths`: the paper's path study (section IV) made measurable on the simulated world.

The paper showed 48 viewers paths on 10 short, 10 medium and 10 long hairstyles, each in one of
five colours, from one of three viewpoints, and had them rate completeness and effectiveness. Here
the same kind of set is rendered by sim_world/ with ground truth, and every path is scored
objectively (path_metrics.py):

- set: for each length, `styles_per_length` styles; curl cycles straight/wavy/curly, colour cycles
  black/brown/auburn/blond/grey, parting, flow and teasing are drawn from a generator seeded with
  (seed, length, i); studio look, person still; every style is seen from every view in `views`.
- per frame: `starts` start pixels drawn (seeded) on the ground-truth hair mask eroded by 4 px
  (sim_world/clicks.py, as the click study draws them); each start planned by every method
  through `FramePlanner`, as the planner service does: the frame's RGB,
  the ground-truth mask (the study isolates planning from segmentation), default parameters,
  default direction, strokes not cut at a length on the head unless `--max-stroke-m` (the
  service's 0.15 m) asks for it: the paper compared the methods' own paths. The mesh baseline meshes the exact depth by default, as the paper's study
  did (its hairstyles were rendered 3D models); `--mesh-depth kinect` gives it the simulated
  Kinect's depth instead, holes where dark hair returns no infrared included, as the live service
  would.
- scored against the renderer's ground truth: orientation for flow alignment (and the estimated
  field's error), the exact depth's hair surface (path_metrics.hair_surface) for 3D length;
  coverage with a comb of `comb_width_m` (its half width in pixels at the hair's median depth).

    hairbot eval-paths [--styles-per-length 10] [--views left,front,right] [--starts 8] [--seed 0]
                       [--comb-width-m 0.05] [--mesh-depth exact|kinect] --out DIR

writes DIR/paths.md (tables, and the comparison with the paper's ratings), DIR/paths.json (the same
numbers, per frame too) and DIR/paths.png (example frames: red mesh-baseline paths, orange image-
based ones, yellow the straighter variant), and prints the table. Rendering takes a few seconds per
view: the default set (90 frames) takes minutes.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from common.jaco.limits import FaceKeepOut
from common.path_region import points_before
from services.planner.frame_planner import METHODS, DepthView, FramePlanner
from services.planner.path_metrics import (
    FrameScore,
    StrokeScore,
    hair_surface,
    orientation_error_deg,
    score_frame,
    score_stroke,
)
from services.planner.plan_result import PlanError
from services.segmenter.face_region import face_region
from sim_world.camera import VIEWS
from sim_world.clicks import sample_clicks
from sim_world.face_truth import face_truth
from sim_world.sim_frame import SimFrame
from sim_world.style import COLORS, CURLS, FLOWS, LENGTHS, PARTINGS, HairStyle
from sim_world.world import World
from studies.path_report import (
    PAPER_RATINGS,
    FigureTile,
    compare_with_paper,
    crop_tile,
    write_figure,
    write_markdown,
)

FIGURE_STYLES_PER_LENGTH = 2  # example frames in the figure: the first styles of each length
MESH_DEPTHS = ("exact", "kinect")


@dataclass(frozen=True)
class StudyConfig:
    styles_per_length: int = 10
    views: tuple[str, ...] = VIEWS
    starts: int = 8
    seed: int = 0
    comb_width_m: float = 0.05  # the simulated comb's swath (sim_world's strokes use 5 cm)
    mesh_depth: str = "exact"  # what the mesh baseline meshes (MESH_DEPTHS, see the docstring)
    # The service ends image-based strokes at 0.15 m, for the arm's reach; the paper compared the
    # methods' own paths, so the study does by default (0 = no cap).
    max_stroke_m: float = 0.0
    face: bool = True  # plan with the face region the segmenter makes from the frame's Kinect depth
    mask_face: bool = False  # the hair mask takes the true face for hair too (the network's error on real photographs)

    def __post_init__(self) -> None:
        if self.styles_per_length < 1 or self.starts < 1 or not self.views:
            raise ValueError("need at least one style per length, one view and one start")
        if self.comb_width_m <= 0 or self.max_stroke_m < 0:
            raise ValueError("comb_width_m must be positive and max_stroke_m >= 0")
        if self.mesh_depth not in MESH_DEPTHS:
            raise ValueError(f"mesh_depth must be one of {MESH_DEPTHS}, got {self.mesh_depth!r}")


@dataclass(frozen=True)
class StudyStyle:
    style: HairStyle
    world_seed: int
    index: int  # within its length


def paper_styles(styles_per_length: int, seed: int = 0) -> list[StudyStyle]:
    """The study's hairstyles: `styles_per_length` per length, curls and colours cycled (offset
    per length, so a small set still mixes them)."""
    out = []
    for li, length in enumerate(LENGTHS):
        for i in range(styles_per_length):
            rng = np.random.default_rng([seed, li, i])
            style = HairStyle(
                length=length,
                curl=CURLS[(i + li) % len(CURLS)],
                color=COLORS[(i + 2 * li) % len(COLORS)],
                parting=str(rng.choice(PARTINGS)),
                flow=str(rng.choice(FLOWS, p=[0.55, 0.25, 0.1, 0.1])),
                teased=float(rng.uniform(0.2, 0.6)),
            )
            out.append(StudyStyle(style, int(rng.integers(2**31)), i))
    return out


@dataclass
class FrameResult:
    """One frame of the study; per method its FrameScore and the paths (None = failed start)."""

    style: str
    length: str
    curl: str
    color: str
    flow: str
    view: str
    world_seed: int
    hair_px: int
    half_width_px: float
    field_ms: float  # shock filter + orientation field + its averaging (FramePlanner's per-frame work)
    field_error_deg: float  # median error of the estimated orientation on the hair
    flow_error_deg: float  # the same for the flow the strokes follow (the field averaged at step k)
    mesh_ms: float  # mesh build (per frame, on the mesh method's first use); NaN if it failed
    mesh_pieces: int  # connected pieces of the hair mesh (0 if it failed)
    scores: dict[str, FrameScore]
    reasons: dict[str, dict[str, int]]  # per method: failure reasons
    face_px: int  # the true face's pixels (sim_world/face_truth.py)
    on_face: dict[str, dict[str, int]]  # per method: strokes that touch the true face, and their points on it
    paths: dict[str, list[np.ndarray | None]] = field(repr=False)


def planning_mask(frame: SimFrame, true_face: np.ndarray, config: StudyConfig) -> np.ndarray:
    """The hair mask the planner is given: the true one, or with `mask_face` the true face too."""
    return frame.hair_mask | true_face if config.mask_face else frame.hair_mask


def study_frame(
    frame: SimFrame, starts: np.ndarray, config: StudyConfig, style: HairStyle, world_seed: int,
    true_face: np.ndarray | None = None,
) -> FrameResult:
    """Plan every start with every method on one frame and score the paths; `true_face` (H, W)
    bool (default: none) is what strokes on the face are counted against."""
    true_face = np.zeros_like(frame.hair_mask) if true_face is None else true_face
    truth_depth = frame.depth_clean_mm.astype(np.float32) * 0.001
    mesh_depth = truth_depth if config.mesh_depth == "exact" else frame.depth_mm.astype(np.float32) * 0.001
    depth = DepthView(mesh_depth, frame.K, frame.T_base_cam)
    hair = frame.hair_mask
    median_depth = float(np.median(truth_depth[hair & (truth_depth > 0)]))
    half_width_px = 0.5 * config.comb_width_m * frame.K[0, 0] / median_depth
    mask = planning_mask(frame, true_face, config)
    face = None
    if config.face:  # as the segmenter makes it: Kinect depth, the head where the system knows it, its mask
        face = face_region(frame.depth_mm, frame.K, frame.T_base_cam, FaceKeepOut.of_head(frame.T_base_head[:3, 3]), mask)
    began = time.perf_counter()
    planner = FramePlanner(frame.rgb, mask, depth, max_stroke_m=config.max_stroke_m or None, face=face)
    field_ms = (time.perf_counter() - began) * 1e3
    field_error = float(np.nanmedian(orientation_error_deg(planner.orientation.theta, frame.orientation)[hair]))
    flow_error = float(np.nanmedian(orientation_error_deg(planner.flow.theta(), frame.orientation)[hair]))
    surface = hair_surface(truth_depth, hair)
    mesh_ms, mesh_pieces = math.nan, 0
    began = time.perf_counter()
    try:
        mesh_pieces = int(planner.mesh().piece.max()) + 1
        mesh_ms = (time.perf_counter() - began) * 1e3
    except PlanError:
        pass  # every mesh start then fails with this reason below
    scores, reasons, paths, on_face = {}, {}, {}, {}
    for method in METHODS:
        mine: list[np.ndarray | None] = []
        strokes: list[StrokeScore | None] = []
        why: dict[str, int] = {}
        for x, y in starts:
            try:
                result = planner.plan((float(x), float(y)), method)
            except PlanError as exc:
                why[exc.reason] = why.get(exc.reason, 0) + 1
                mine.append(None)
                strokes.append(None)
                continue
            mine.append(result.points)
            strokes.append(score_stroke(result.points, frame.orientation, surface, frame.K,
                                        result.elapsed_s * 1e3, result.stop_reason))  # fmt: skip
        scores[method] = score_frame(mine, strokes, hair, half_width_px)
        reasons[method], paths[method] = why, mine
        planned = [p for p in mine if p is not None]
        touching = [p for p in planned if points_before(true_face, p) < len(p)]
        on_points = sum(int(true_face[np.round(p[:, 1]).astype(int).clip(0, true_face.shape[0] - 1),
                                      np.round(p[:, 0]).astype(int).clip(0, true_face.shape[1] - 1)].sum()) for p in planned)
        on_face[method] = {"strokes": len(touching), "points": on_points}
    return FrameResult(
        style=style.name, length=style.length, curl=style.curl, color=style.color, flow=style.flow,
        view=frame.view, world_seed=world_seed, hair_px=int(hair.sum()), half_width_px=half_width_px,
        field_ms=field_ms, field_error_deg=field_error, flow_error_deg=flow_error, mesh_ms=mesh_ms,
        mesh_pieces=mesh_pieces, scores=scores, reasons=reasons, paths=paths, face_px=int(true_face.sum()),
        on_face=on_face,
    )  # fmt: skip


def run_study(config: StudyConfig, log=None) -> tuple[list[FrameResult], list[FigureTile]]:
    """Render and score every frame of the set; the figure's tiles on the side."""
    results, tiles = [], []
    for n, item in enumerate(paper_styles(config.styles_per_length, config.seed)):
        world = World(item.style, item.world_seed, randomize="none", motion=0.0)
        for v, view in enumerate(config.views):
            began = time.perf_counter()
            frame = world.render(view, 0.0)
            true_face = face_truth(world.head, frame)
            rng = np.random.default_rng([config.seed, n, v])
            starts = sample_clicks(planning_mask(frame, true_face, config), config.starts, rng)
            result = study_frame(frame, starts, config, item.style, item.world_seed, true_face)
            results.append(result)
            if item.index < FIGURE_STYLES_PER_LENGTH and v == n % len(config.views):
                label = f"{item.style.name} {item.style.color} {view}"
                tiles.append(crop_tile(frame.rgb, frame.hair_mask, result.paths, starts, label))
            if log is not None:
                log(f"[{len(results)}] {item.style.name} {item.style.color} {view}: "
                    f"{time.perf_counter() - began:.1f} s")  # fmt: skip
    return results, tiles


def _mean(values: list[float]) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return float(np.mean(finite)) if finite else math.nan


def _median(values: list[float]) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return float(np.median(finite)) if finite else math.nan


def summarise(results: list[FrameResult], method: str) -> dict[str, float]:
    """One method over frames: stroke means over all successful strokes, coverage over frames."""
    scores = [r.scores[method] for r in results]
    strokes = [s for f in scores for s in f.strokes]
    starts, failed = sum(f.starts for f in scores), sum(f.failed for f in scores)
    prep = [r.mesh_ms for r in results] if method == "mesh" else [r.field_ms for r in results]
    stops = Counter(s.stop_reason for s in strokes)
    failures = sum((Counter(r.reasons[method]) for r in results), Counter())
    return {
        "frames": len(results),
        "starts": starts,
        "failed_share": failed / starts if starts else math.nan,
        "flow_alignment": _mean([s.flow_alignment for s in strokes]),
        "length_px": _mean([s.length_px for s in strokes]),
        "length_m": _mean([s.length_m for s in strokes]),
        "straightness": _mean([s.straightness for s in strokes]),
        "coverage": _mean([f.coverage for f in scores]),
        "path_ms_median": _median([s.time_ms for s in strokes]),
        "frame_ms_median": _median(prep),
        "stop_reasons": dict(stops.most_common()),
        "failure_reasons": dict(failures.most_common()),
        "strokes": len(strokes),
        "strokes_on_face": sum(r.on_face[method]["strokes"] for r in results),
        "points_on_face": sum(r.on_face[method]["points"] for r in results),
    }


def frame_json(r: FrameResult) -> dict:
    """A frame's numbers for paths.json (no point lists)."""
    methods = {}
    for m, f in r.scores.items():
        stops: dict[str, int] = {}
        for s in f.strokes:
            stops[s.stop_reason] = stops.get(s.stop_reason, 0) + 1
        methods[m] = {
            "starts": f.starts, "failed": f.failed, "coverage": f.coverage, "strokes": len(f.strokes),
            "flow_alignment_mean": _mean([s.flow_alignment for s in f.strokes]),
            "length_px_mean": _mean([s.length_px for s in f.strokes]),
            "length_m_mean": _mean([s.length_m for s in f.strokes]),
            "straightness_mean": _mean([s.straightness for s in f.strokes]),
            "stop_reasons": stops, "failure_reasons": r.reasons[m], "on_face": r.on_face[m],
        }  # fmt: skip
    keys = ("style", "length", "curl", "color", "flow", "view", "world_seed", "hair_px", "half_width_px", "field_ms",
            "field_error_deg", "flow_error_deg", "mesh_ms", "mesh_pieces", "face_px")
    return {**{k: getattr(r, k) for k in keys}, "methods": methods}


def _finite(obj: object) -> object:
    """NaN -> None, so paths.json is strict JSON."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    return obj


def study_report(config: StudyConfig, results: list[FrameResult], wall_s: float) -> dict:
    """Everything paths.json holds (NaN written as null)."""
    report: dict = _finite({
        "config": {**asdict(config), "views": list(config.views), "methods": list(METHODS)},
        "summary": {m: summarise(results, m) for m in METHODS},
        "by_length": {
            length: {m: summarise(mine, m) for m in METHODS}
            for length in LENGTHS if (mine := [r for r in results if r.length == length])
        },
        "by_view": {
            view: {m: summarise(mine, m) for m in METHODS}
            for view in config.views if (mine := [r for r in results if r.view == view])
        },
        "field_error_deg_median": _median([r.field_error_deg for r in results]),
        "flow_error_deg_median": _median([r.flow_error_deg for r in results]),
        "mesh_pieces_median": _median([float(r.mesh_pieces) for r in results if r.mesh_pieces]),
        "frames": [frame_json(r) for r in results],
        "wall_s": wall_s,
        "loadavg": list(os.getloadavg()),
        "cpus": os.cpu_count(),
    })  # fmt: skip
    report["paper_ratings"] = PAPER_RATINGS
    report["paper_comparison"] = compare_with_paper(report["summary"])
    return report


def face_line(report: dict) -> str:
    """Strokes and path points (comb poses) on the true face, per method."""
    cfg, summary = report["config"], report["summary"]
    how = ("with the face region" if cfg["face"] else "without the face region") + (
        ", the hair mask taking the face for hair" if cfg["mask_face"] else "")
    per = "; ".join(f"{m} {summary[m]['strokes_on_face']} of {summary[m]['strokes']} strokes, "
                    f"{summary[m]['points_on_face']} points" for m in cfg["methods"])
    return f"on the true face ({how}): {per}"


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("eval-paths", help="score the planners on the paper-style simulated set",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    p.add_argument("--styles-per-length", type=int, default=10, help="hairstyles per length (paper: 10)")
    p.add_argument("--views", default=",".join(VIEWS), help="comma-separated views (left, front, right)")
    p.add_argument("--starts", type=int, default=8, help="start points per frame, planned with every method")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--comb-width-m", type=float, default=0.05, help="the comb's swath for coverage, metres")
    p.add_argument("--mesh-depth", choices=MESH_DEPTHS, default="exact", help="what the mesh baseline meshes")
    p.add_argument("--max-stroke-m", type=float, default=0.0,
                   help="end image-based strokes at this length on the hair, as the service does (0.15); 0: no cap")
    p.add_argument("--no-face", action="store_true", help="plan without the face region (the segmenter's, from the Kinect depth)")
    p.add_argument("--mask-face", action="store_true",
                   help="give the planner a hair mask that takes the true face for hair too, as the network does on real photographs")
    p.add_argument("--out", required=True, type=Path, help="folder for paths.md, paths.json, paths.png")
    p.set_defaults(func=run_eval_paths)


def run_eval_paths(args: argparse.Namespace) -> int:
    try:
        config = StudyConfig(args.styles_per_length, tuple(v.strip() for v in args.views.split(",") if v.strip()),
                             args.starts, args.seed, args.comb_width_m, args.mesh_depth,
                             args.max_stroke_m, not args.no_face, args.mask_face)  # fmt: skip
        for view in config.views:
            if view not in VIEWS:
                raise ValueError(f"unknown view {view!r}; allowed: {', '.join(VIEWS)}")
    except ValueError as exc:
        print(f"hairbot eval-paths: error: {exc}", file=sys.stderr)
        return 2
    began = time.perf_counter()
    results, tiles = run_study(config, log=lambda line: print(line, file=sys.stderr, flush=True))
    report = study_report(config, results, time.perf_counter() - began)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "paths.json").write_text(json.dumps(report, indent=1))
    table = write_markdown(report, args.out / "paths.md")
    write_figure(tiles, args.out / "paths.png")
    print(table)
    print(face_line(report))
    return 0
