"""Why the straighter variant's strokes end early, and its parameter swept, on the eval-paths renders.

    python -m studies.planner_straight [STYLES_PER_LENGTH] [CACHE.pkl]   (defaults: 2, none)

Renders the first STYLES_PER_LENGTH styles of each length of `hairbot eval-paths`'s set from its
three views with its start points (seed 0), builds each frame's FramePlanner once (the rendering
and the field are cached in CACHE.pkl when given), then traces every start with each variant and
scores it as eval-paths does (path_metrics). Prints, per variant: why strokes end, flow alignment,
length (px, m), straightness, coverage; and, for the variant's strokes that leave the hair, the
angle between their last step and the flow there (median): how far the heading had drifted off
the flow; and the paired difference to the first variant ("image") per start (length, a failed
start counting 0) and per frame (coverage), mean +- standard error. Last, the alternative way to
straighten strokes: the plain method on the flow averaged over a wider window. Not a test: rendering takes seconds per view. Figures quoted in ALGORITHMS.md.
"""

from __future__ import annotations

import math
import os
import pickle
import sys
from collections import Counter
from pathlib import Path

import numpy as np

from services.planner.frame_planner import DEFAULT_PATH_PARAMS, FramePlanner
from services.planner.path_integrator import FLOW_SMOOTHING_PX, FlowField, PathParams, StopReason, trace_path
from services.planner.path_metrics import coverage, hair_surface, score_stroke
from services.planner.structure_tensor import OrientationField
from studies.planner_turn_stops import frames


def prepared(styles_per_length: int, cache: Path | None) -> list[dict]:
    """Per frame: the planner's flow field, the truth and what scoring needs."""
    if cache is not None and cache.exists():
        return pickle.loads(cache.read_bytes())
    out = []
    for frame, starts in frames(styles_per_length):
        hair = frame.hair_mask
        depth = frame.depth_clean_mm.astype(np.float32) * 0.001
        half_width = 0.5 * 0.05 * frame.K[0, 0] / float(np.median(depth[hair & (depth > 0)]))
        out.append({"flow": FramePlanner(frame.rgb, hair).flow, "truth": frame.orientation, "hair": hair,
                    "surface": hair_surface(depth, hair), "K": frame.K, "starts": starts,
                    "half_width": half_width})  # fmt: skip
    if cache is not None:
        cache.write_bytes(pickle.dumps(out))
    return out


def run_variant(data: list[dict], params: PathParams) -> dict[str, float | str]:
    stops: Counter[str] = Counter()
    align, length_px, length_m, straight, cover, drift, per_start = [], [], [], [], [], [], []
    for f in data:
        paths = []
        for x, y in f["starts"]:
            path = trace_path(f["flow"], (float(x), float(y)), params)
            per_start.append(6.0 * (len(path.points) - 1))
            if len(path.points) < 2:
                continue
            paths.append(path.points)
            stops[path.stop_reason.value] += 1
            s = score_stroke(path.points, f["truth"], f["surface"], f["K"], 0.0, path.stop_reason.value)
            align.append(s.flow_alignment)
            length_px.append(s.length_px)
            length_m.append(s.length_m)
            straight.append(s.straightness)
            if path.stop_reason is StopReason.LEFT_HAIR:
                (px, py), (qx, qy) = path.points[-2], path.points[-1]
                t = float(f["flow"].theta()[int(round(qy)), int(round(qx))])
                d = abs(math.atan2(qy - py, qx - px) - t) % math.pi
                drift.append(math.degrees(min(d, math.pi - d)))
        cover.append(coverage(paths, f["hair"], f["half_width"]))
    return {
        "flow_alignment": float(np.nanmean(align)), "length_px": float(np.mean(length_px)),
        "length_m": float(np.nanmean(length_m)), "straightness": float(np.nanmean(straight)),
        "coverage": float(np.mean(cover)), "edge_drift_deg": float(np.median(drift)) if drift else math.nan,
        "stops": ", ".join(f"{k} {v}" for k, v in stops.most_common()),
        "per_start_px": per_start, "per_frame_coverage": cover,
    }  # fmt: skip


def coarser(data: list[dict], sigma_px: float) -> list[dict]:
    """The frames with their flow averaged over sigma_px in all (not only FLOW_SMOOTHING_PX): the
    averaged field averaged again, Gaussians adding in quadrature."""
    extra = math.sqrt(sigma_px**2 - FLOW_SMOOTHING_PX**2)
    out = []
    for f in data:
        flow = f["flow"]
        field = OrientationField(flow.theta().astype(np.float32), np.hypot(flow.c2, flow.s2).astype(np.float32))
        out.append({**f, "flow": FlowField.from_orientation(field, f["hair"], smoothing_px=extra)})
    return out


def variants() -> dict[str, tuple[PathParams, float]]:
    """label -> (params, the flow's averaging sigma px)."""
    k = FLOW_SMOOTHING_PX
    out = {"image (euler, s 0)": (DEFAULT_PATH_PARAMS["image"], k), "rk2, s 0": (PathParams(integrator="rk2"), k)}
    for s in (0.5, 0.7, 0.8, 0.9):
        out[f"rk2, s {s}"] = (PathParams(integrator="rk2", straightness=s), k)
    for sigma in (12.0, 18.0, 24.0):  # the alternative: straighter by averaging the field wider
        out[f"euler, s 0, field averaged over {sigma:.0f} px"] = (DEFAULT_PATH_PARAMS["image"], sigma)
    return out


def main(styles_per_length: int, cache: Path | None) -> None:
    data = prepared(styles_per_length, cache)
    print(f"{len(data)} frames, {sum(len(f['starts']) for f in data)} starts")
    print("| variant | flow alignment | length px | length m | straightness | coverage | drift at left_hair deg "
          "| length px vs image, paired | coverage vs image, paired | stops |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    base = None
    for label, (params, sigma) in variants().items():
        r = run_variant(data if sigma == FLOW_SMOOTHING_PX else coarser(data, sigma), params)
        base = base or r
        dl = np.subtract(r["per_start_px"], base["per_start_px"])
        dc = np.subtract(r["per_frame_coverage"], base["per_frame_coverage"])
        print(f"| {label} | {r['flow_alignment']:.3f} | {r['length_px']:.0f} | {r['length_m']:.3f} | "
              f"{r['straightness']:.3f} | {r['coverage']:.3f} | {r['edge_drift_deg']:.1f} | "
              f"{dl.mean():+.1f} +- {dl.std(ddof=1) / math.sqrt(len(dl)):.1f} | "
              f"{dc.mean():+.3f} +- {dc.std(ddof=1) / math.sqrt(len(dc)):.3f} | {r['stops']} |")  # fmt: skip
    print(f"load average {os.getloadavg()}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 2, Path(sys.argv[2]) if len(sys.argv) > 2 else None)
