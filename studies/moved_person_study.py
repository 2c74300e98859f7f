"""The person sits elsewhere than the arm was set up for: the head estimate, the keep-outs placed
from it, and the comb's force, against the configured head (issue 22's benchmark).

The simulated Kinect is mounted (it films the default position); the head reference is a frame of
the same person sitting at the configured position (as `hairbot head-reference` takes it). Then
the person sits `--offsets` away and sways. Per offset:
- the head estimate (services/segmenter/head_tracking.py) over a second of frames at 30 Hz,
  each frame on its own, against the true head centre: its error (mm) and cost (ms);
- with `[safety] follow_head` off (the keep-outs at the configured head) and on (at the estimate):
  clicks on the frame are planned and each ok plan runs in the driver on the simulated arm, the
  person swaying; the ok plans, force stops and peak force (median, max), or the refusal.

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


def strokes(world, view: str, clicks: int, safety: SafetySettings, head: HeadEstimate | None) -> dict:
    centre, why = safety.head_to_plan(head, 0.0)
    if centre is None:
        return {"refused": why}
    plans = plans_for(world, clicks, limits=safety.limits(0.05, centre), views=(view,))
    runs = [run_once(world, plan, 1.0, YieldSettings(enabled=False), safety, head if safety.follow_head else None) for plan in plans]
    peaks = [r["peak_force_n"] for r in runs]
    return {"ok_plans": len(plans), "done": sum(r["outcome"] == "done" for r in runs),
            "force_stops": sum(r["outcome"] == "stopped" and r["reason"].startswith("force") for r in runs),
            "other_ends": sorted({r["reason"] for r in runs if r["outcome"] not in ("done",) and not r["reason"].startswith("force")}),
            "peak_force_n": {"median": round(float(np.median(peaks)), 2) if peaks else None,
                             "max": round(float(np.max(peaks)), 2) if peaks else None}}


def study(style: str, view: str, offsets: list[tuple[float, float, float]], clicks: int) -> dict:
    from sim_world.head import HeadParams
    from sim_world.style import HairStyle
    from sim_world.world import World

    configured = SafetySettings()
    mount = HeadParams().pose()
    hair = HairStyle.parse(style)
    still = World(hair, seed=0, motion=0.0, cameras_around=mount)
    ref = still.render(view, 0.0)
    reference = HeadReference(ref.depth_mm, ref.hair_mask, ref.K, ref.T_base_cam, configured.head_centre)
    rows = []
    for offset in offsets:
        person = World(hair, seed=0, motion=1.0, cameras_around=mount,
                       head=HeadParams(centre_m=tuple(configured.head_centre + np.asarray(offset))))
        head, errors, costs = estimate_head(HeadTracker(reference), person, view)
        rows.append({
            "offset_m": list(offset),
            "estimate_error_mm": {"median": round(float(np.nanmedian(errors)) * 1000, 1),
                                  "max": round(float(np.nanmax(errors)) * 1000, 1), "not_ok": int(np.isnan(errors).sum())},
            "estimate_ms": {"median": round(float(np.median(costs)), 2), "max": round(float(np.max(costs)), 2)},
            "configured_head": strokes(person, view, clicks, configured, None),
            "follow_head": strokes(person, view, clicks, SafetySettings(follow_head=True), head),
        })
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
