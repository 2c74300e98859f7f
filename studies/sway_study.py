"""Benchmark: strokes run by the driver against a swaying simulated person, force yield on and off.

For each style and view a frame of the simulated person (`sim.motion = 1`, the default sway) is
rendered at t = 0; clicks on its hair (`sim_world.clicks`) are traced (image method) and planned
from HOME as the trajectory service plans them (`plan_stroke`, `SafetySettings` defaults). Each ok
plan then runs, as an accepted preview, in the real `ArmDriver` on a `SimArm` whose force comes from
the same world's contact model with the head where the sway has taken it: the run starts
`--delays` seconds after the frame (the time a person takes to look at the preview and accept).
Every run is made twice, with force yield and without. Per setting: how many runs ended done or
stopped on force, the peak force over the runs (median, max), the largest yield, and after a force
trip the largest force that followed (which giving way should keep under the limit + 1 N).

No bus and no real time: the driver's clock is stepped, so a run of 20 s takes a few seconds.

    python -m studies.sway_study [--styles medium-wavy,short-curly] [--clicks 6] [--delays 1,2,3] [--motion 1]
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from benchmarks.arm_strokes import preview_of
from common.jaco import model as jm
from common.messages import Decision, Heartbeat
from services.arm_jaco.arm_driver import ArmDriver, DriverSettings
from services.arm_jaco.force_yield import YieldSettings
from services.arm_jaco.sim_arm import SimArm, WorldContact

DT = 0.01
LIMIT_N = DriverSettings().force_limit_n
SETTINGS = {"yield": YieldSettings(enabled=True), "no yield": YieldSettings(enabled=False)}


def plans_for(world, clicks: int, seed: int = 1, limits=None, views: tuple[str, ...] | None = None,
              points: dict | None = None) -> list:
    """Ok stroke plans from HOME for clicks on each view's frame at t = 0 (within `limits`;
    default: [safety]'s defaults at 5 cm/s; views: default all three); `points`: the clicks
    ((N, 2) pixels) per view instead of `clicks` drawn on the hair."""
    from common.hair_plane import fit_hair_plane, hair_points
    from common.jaco.safety_settings import SafetySettings
    from services.planner.frame_planner import DepthView, FramePlanner
    from services.planner.plan_result import PlanError
    from services.trajectory.depth_lookup import MissingDepthError
    from services.trajectory.stroke_plan import PlannerSettings, plan_stroke
    from sim_world.camera import VIEWS
    from sim_world.clicks import sample_clicks

    limits = limits or SafetySettings().limits(0.05)
    plans = []
    for view in views or VIEWS:
        frame = world.render(view, 0.0)
        found = fit_hair_plane(hair_points(frame.hair_mask, frame.depth_mm, frame.K, 0.001))
        planner = FramePlanner(frame.rgb, frame.hair_mask, DepthView(frame.depth_mm * 0.001, frame.K))
        picks = points[view] if points is not None else sample_clicks(frame.hair_mask, clicks, np.random.default_rng(seed))
        for x, y in picks:
            try:
                pixels = planner.plan((float(x), float(y)), "image").points
                plan = plan_stroke(pixels, frame.depth_mm, frame.K, frame.T_base_cam, found,
                                   jm.HOME_Q, limits, PlannerSettings())
            except (PlanError, MissingDepthError):
                continue
            if plan.ok:
                plans.append(plan)
    return plans


def run_once(world, plan, delay_s: float, force_yield: YieldSettings, safety=None, head=None) -> dict:
    """One accepted run from HOME, starting `delay_s` after the planned frame; its outcome. With
    `safety` ([safety] settings) and `head` (a HeadEstimate, fed to the driver every cycle), the
    preview is stamped as planned around that head."""
    clock = {"t": delay_s}
    arm = SimArm(WorldContact(world), dt=DT, clock=lambda: clock["t"])
    driver = ArmDriver(arm, DriverSettings(force_yield=force_yield, **({"safety": safety} if safety else {})))
    preview = preview_of(plan.trajectory, plan.comb.poses)
    if head is not None:
        preview.head_centre_m = np.array(head.centre_m)
        driver.head(head, 0.0)
    driver.preview(preview, 0.0)
    driver.decide(Decision(trajectory_id=preview.trajectory_id, content_hash=preview.content_hash, accept=True,
                           source="sway_study"), 0.0)
    forces, yields, now, tripped = [], [], 0.0, None
    for _ in range(int((preview.duration_s + 30.0) / DT)):
        now += DT
        clock["t"] = delay_s + now
        driver.heartbeat(Heartbeat(source="sway_study", trajectory_id=preview.trajectory_id), now)
        if head is not None:
            driver.head(head, now)
        cycle = driver.step(now)
        forces.append(cycle.state.force_n)
        yields.append(cycle.state.yield_m)
        if tripped is None and cycle.state.status == "stopping" and "force" in cycle.state.stop_reason:
            tripped = len(forces) - 1
        ends = [e for e in cycle.events if e.event in ("done", "stopped", "rejected", "fault")]
        if ends:
            return _outcome(ends[0].event, ends[0].reason, forces, yields, tripped)
    return _outcome("timeout", "", forces, yields, tripped)


def _outcome(event: str, reason: str, forces: list[float], yields: list[float], tripped: int | None) -> dict:
    """A run's outcome; `peak_after_trip_n`: the largest force from the first force trip on (None without one)."""
    return {"outcome": event, "reason": reason, "peak_force_n": max(forces), "max_yield_m": max(yields),
            "peak_after_trip_n": None if tripped is None else max(forces[tripped:])}


def study(styles: list[str], clicks: int, delays: list[float], motion: float = 1.0) -> dict:
    from sim_world.settings import SimSettings, build_world

    runs: dict[str, list[dict]] = {name: [] for name in SETTINGS}
    planned = 0
    for style in styles:
        world = build_world(SimSettings(style=style, motion=motion))
        plans = plans_for(world, clicks)
        planned += len(plans)
        for index, plan in enumerate(plans):
            for delay in delays:
                for name, settings in SETTINGS.items():
                    runs[name].append(run_once(world, plan, delay, settings) | {"style": style, "plan": index, "delay_s": delay})
    summary = {}
    for name, rs in runs.items():
        peaks = np.array([r["peak_force_n"] for r in rs]) if rs else np.zeros(1)
        after_trip = [r["peak_after_trip_n"] for r in rs if r["peak_after_trip_n"] is not None]
        summary[name] = {
            "runs": len(rs),
            "done": sum(r["outcome"] == "done" for r in rs),
            "force_stops": sum(r["outcome"] == "stopped" and r["reason"].startswith("force") for r in rs),
            "other": sum(r["outcome"] not in ("done", "stopped") for r in rs),
            "peak_force_n": {"median": round(float(np.median(peaks)), 2), "p90": round(float(np.percentile(peaks, 90)), 2),
                             "max": round(float(peaks.max()), 2)},
            "max_yield_mm": round(1000 * max((r["max_yield_m"] for r in rs), default=0.0), 1),
            # After a trip the force should fall: over the limit + 1 N (or the 15 N cap) it did not.
            "runs_with_a_trip": len(after_trip),
            "peak_after_trip_n": round(max(after_trip, default=0.0), 2),
            "after_trip_over_limit_plus_1n": sum(f > LIMIT_N + 1.0 for f in after_trip),
            "after_trip_over_15n": sum(f > 15.0 for f in after_trip),
            "worst": sorted(rs, key=lambda r: -r["peak_force_n"])[:3],
        }
    return {"styles": styles, "clicks_per_view": clicks, "delays_s": delays, "motion": motion, "ok_plans": planned,
            "summary": summary}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--styles", default="medium-wavy,short-curly", help="comma-separated LENGTH-CURL styles")
    parser.add_argument("--clicks", type=int, default=6, help="clicks per view")
    parser.add_argument("--delays", default="1,2,3", help="seconds from the frame to the accept, comma-separated")
    parser.add_argument("--motion", type=float, default=1.0, help="the sway's size ([sim] motion; 1 is a person's)")
    args = parser.parse_args(argv)
    result = study(args.styles.split(","), args.clicks, [float(d) for d in args.delays.split(",")], args.motion)
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
