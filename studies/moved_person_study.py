"""The person sits elsewhere than the arm was set up for: the head estimate, the keep-outs placed
from it, and the comb's force, against the configured head (issue 22's benchmark).

The simulated Kinect is mounted (it films the default position); the head reference is a frame of
the same person sitting at the configured position (as `hairbot head-reference` takes it). Then
the person sits `--offsets` away and sways. Per offset:
- the head estimate (services/segmenter/head_tracking.py) over a second of frames at 30 Hz,
  each frame on its own, against the true head centre: its error (mm) and cost (ms);
- with `[safety] follow_head` off (the keep-outs at the configured head) and on (at the estimate):
  clicks on the same places of the hair (drawn on a frame of the person sat where the arm was set
  up for, and moved with the head to where those places are now) are planned and each ok plan runs in the driver on the simulated arm, the
  person swaying; the ok plans, force stops and peak force (median, max), or the refusal; and
  for the clicks planned both here and with the person where the arm was set up for (the first
  offset, 0,0,0 by default), the largest rise of their peak force.

    python -m studies.moved_person_study [--offsets 0,0,0;0,0.06,0;0,0.12,0] [--view left] [--clicks 8]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from common.jaco.safety_settings import SafetySettings
from common.messages import HeadEstimate
from services.arm_jaco.force_yield import YieldSettings
from services.segmenter.head_tracking import HeadReference, HeadTracker
from studies.head_tracking_study import parse_offsets
from studies.sway_study import plans_for, run_once

FRAME_DT = 1.0 / 30.0


def estimate_head(tracker: HeadTracker, world, view: str, seconds: float = 1.0) -> tuple[HeadEstimate, list[float], list[float]]:
    """The last of a second of estimates, and every frame's error (m) and cost (ms)."""
    errors, costs, head = [], [], None
    for k in range(int(seconds / FRAME_DT)):
        frame = world.render(view, k * FRAME_DT)
        started = time.perf_counter()
        found = tracker.update(frame.depth_mm, frame.hair_mask, frame.K, frame.T_base_cam)
        costs.append((time.perf_counter() - started) * 1e3)
        errors.append(float(np.linalg.norm(found.centre_m - frame.T_base_head[:3, 3])) if found.ok else float("nan"))
        head = HeadEstimate(frame_stamp_ns=1, frame_seq=k, ok=found.ok, centre_m=found.centre_m, motion=found.motion,
                            matched=found.matched, rms_m=min(found.rms_m, 1.0), reason=found.reason)
    return head, errors, costs


def same_points(aligned, moved, clicks: np.ndarray) -> np.ndarray:
    """The pixels of `moved` (a frame of the person sat elsewhere) that show the points of the head
    that `clicks` (N, 2) showed in `aligned`: the same places on the hair, by the true head motion."""
    from common.geometry import back_project, project, to_base

    px = np.round(clicks).astype(int)
    z = aligned.depth_mm[px[:, 1], px[:, 0]] * 0.001
    seen = z > 0
    points = to_base(back_project(np.asarray(clicks, float)[seen], z[seen], aligned.K), aligned.T_base_cam)
    motion = moved.T_base_head @ np.linalg.inv(aligned.T_base_head)
    out, depth = project(points @ motion[:3, :3].T + motion[:3, 3], moved.K, moved.T_base_cam)
    h, w = moved.depth_mm.shape
    inside = (depth > 0) & (out[:, 0] >= 0) & (out[:, 0] < w) & (out[:, 1] >= 0) & (out[:, 1] < h)
    return out[inside]


def strokes(world, view: str, points: np.ndarray, safety: SafetySettings, head: HeadEstimate | None) -> dict:
    """Each click planned and, when ok, run; `peaks_n`: the peak force per click (None: no ok plan)."""
    centre, why = safety.head_to_plan(head, 0.0)
    if centre is None:
        return {"refused": why}
    runs: list[dict | None] = []
    for point in points:
        plans = plans_for(world, 0, limits=safety.limits(0.05, centre), views=(view,), points={view: [point]})
        runs.append(run_once(world, plans[0], 1.0, YieldSettings(enabled=False), safety,
                             head if safety.follow_head else None) if plans else None)
    done = [r for r in runs if r is not None]
    peaks = [r["peak_force_n"] for r in done]
    return {"ok_plans": len(done), "done": sum(r["outcome"] == "done" for r in done),
            "force_stops": sum(r["outcome"] == "stopped" and r["reason"].startswith("force") for r in done),
            "other_ends": sorted({r["reason"] for r in done if r["outcome"] != "done" and not r["reason"].startswith("force")}),
            "peak_force_n": {"median": round(float(np.median(peaks)), 2) if peaks else None,
                             "max": round(float(np.max(peaks)), 2) if peaks else None},
            "peaks_n": [None if r is None else round(r["peak_force_n"], 2) for r in runs]}


def paired(moved: dict, aligned: dict) -> dict:
    """The same clicks' peak forces, moved against aligned, where both planned (N)."""
    if "refused" in moved or "refused" in aligned:
        return {}
    both = [(m, a) for m, a in zip(moved["peaks_n"], aligned["peaks_n"], strict=True) if m is not None and a is not None]
    diffs = [m - a for m, a in both]
    return {"clicks": len(both), "largest_rise_n": round(max(diffs), 2) if diffs else None,
            "median_change_n": round(float(np.median(diffs)), 2) if diffs else None}


def study(style: str, view: str, offsets: list[tuple[float, float, float]], clicks: int) -> dict:
    from sim_world.clicks import sample_clicks
    from sim_world.head import HeadParams
    from sim_world.style import HairStyle
    from sim_world.world import World

    configured = SafetySettings()
    mount = HeadParams().pose()
    hair = HairStyle.parse(style)
    still = World(hair, seed=0, motion=0.0, cameras_around=mount)
    ref = still.render(view, 0.0)
    reference = HeadReference(ref.depth_mm, ref.hair_mask, ref.K, ref.T_base_cam, configured.head_centre)
    aligned = World(hair, seed=0, motion=1.0, cameras_around=mount).render(view, 0.0)
    picked = sample_clicks(aligned.hair_mask, clicks, np.random.default_rng(1))
    rows = []
    for offset in offsets:
        person = World(hair, seed=0, motion=1.0, cameras_around=mount,
                       head=HeadParams(centre_m=tuple(configured.head_centre + np.asarray(offset))))
        points = same_points(aligned, person.render(view, 0.0), picked)
        head, errors, costs = estimate_head(HeadTracker(reference), person, view)
        rows.append({
            "offset_m": list(offset),
            "estimate_error_mm": {"median": round(float(np.nanmedian(errors)) * 1000, 1),
                                  "max": round(float(np.nanmax(errors)) * 1000, 1), "not_ok": int(np.isnan(errors).sum())},
            "estimate_ms": {"median": round(float(np.median(costs)), 2), "max": round(float(np.max(costs)), 2)},
            "clicks_on_the_same_hair": len(points),
            "configured_head": strokes(person, view, points, configured, None),
            "follow_head": strokes(person, view, points, SafetySettings(follow_head=True), head),
        })
    for row in rows:  # the same clicks against the person sat where the arm was set up for (the first offset)
        row["follow_head_against_aligned"] = paired(row["follow_head"], rows[0]["follow_head"])
        row["configured_head_against_aligned"] = paired(row["configured_head"], rows[0]["configured_head"])
    return {"style": style, "view": view, "clicks": clicks, "rows": rows}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--style", default="medium-wavy")
    parser.add_argument("--view", default="left", choices=("left", "front", "right"))
    parser.add_argument("--offsets", default="0,0,0;0,0.06,0;0.06,0,0;0,0.12,0", help="m from the configured head (x,y,z;...)")
    parser.add_argument("--clicks", type=int, default=8)
    args = parser.parse_args(argv)
    print(json.dumps(study(args.style, args.view, parse_offsets(args.offsets), args.clicks), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
