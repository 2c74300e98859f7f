"""The person shifts in the seat during a stroke: how fast the driver reacts, and whether the comb
stays out of the moved head's skull keep-out (issue 22's mid-stroke benchmark).

The simulated Kinect is mounted (it films the configured position), the head reference is a still
frame of the person there (as `hairbot head-reference` takes it), and `[safety] follow_head` is on.
Clicks on a frame are planned around the head estimate, as the trajectory service plans them; each
ok plan runs in the real `ArmDriver` on the simulated arm, and `--after` seconds after the comb
first touches the hair the person (who also sways) shifts by each of `--shifts` (metres, base
frame) over `--over` seconds. The camera runs at 30 Hz: each frame is tracked
(services/segmenter/head_tracking.py) and its estimate reaches the driver `--latency` seconds
after the frame (camera, segmenter and bus), as head/estimate does.

A shift within `[safety] head_moved_m` makes the rest of the stroke follow the head (unless
`--no-follow`); a larger one stops it. Per run: the time from the start of the shift to the
driver's reaction (stopping) and to the comb leaving the hair (no force), the estimate's error
while the head moves, the largest force after the shift began and how long after the head stopped
the force was last over the driver's limit, and the comb's deepest intrusion
into the skull keep-out of the head where it truly is at each cycle (`SkullKeepOut`, which allows
`allowance_mm`).

    python -m studies.head_shift_study [--styles medium-wavy] [--views left] [--clicks 6]
        [--shifts 0,0.03,0] [--over 0.3] [--after 1.0] [--latency 0.07] [--no-follow] [--runs]
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from benchmarks.arm_strokes import preview_of
from common.jaco import model as jm
from common.jaco.safety_settings import SafetySettings
from common.messages import Decision, HeadEstimate, Heartbeat
from services.arm_jaco.arm_driver import ArmDriver, DriverSettings
from services.segmenter.head_tracking import HeadReference, HeadTracker
from studies.head_tracking_study import parse_offsets
from studies.moved_person_study import estimate_head
from studies.sway_study import plans_for

DT = 0.01
FRAME_DT = 1.0 / 30.0


def _estimate(found, seq: int, frame_s: float = 0.0) -> HeadEstimate:
    return HeadEstimate(frame_stamp_ns=int(round(frame_s * 1e9)), frame_seq=seq, ok=found.ok, centre_m=found.centre_m, motion=found.motion,
                        matched=found.matched, rms_m=min(found.rms_m, 1.0), reason=found.reason)


def run_shifted(world, plan, head: HeadEstimate, tracker: HeadTracker, view: str, safety: SafetySettings,
                shift_m, over_s: float, after_s: float, latency_s: float) -> dict:
    """One accepted run, started at world time 0, with the estimate from each 30 Hz frame reaching
    the driver `latency_s` after it; the person shifts `after_s` after the comb first touches."""
    from services.arm_jaco.sim_arm import SimArm, WorldContact
    from sim_world.live_frame import HeadShift

    world.shift = shift = None

    clock = {"t": 0.0}
    arm = SimArm(WorldContact(world), dt=DT, clock=lambda: clock["t"])
    driver = ArmDriver(arm, DriverSettings(safety=safety))
    preview = preview_of(plan.trajectory, plan.comb.poses)
    preview.head_centre_m = np.array(head.centre_m)
    driver.head(head, 0.0)
    driver.preview(preview, 0.0)
    driver.decide(Decision(trajectory_id=preview.trajectory_id, content_hash=preview.content_hash, accept=True,
                           source="head_shift_study"), 0.0)
    shift = world.shift
    inbox: list[tuple[float, HeadEstimate]] = []  # estimates on their way to the driver
    next_frame, seq, errors = 0.0, 0, []
    reacted = clear = passed = None  # when the driver reacted, the comb was clear, the head passed head_moved_m
    peak_after, deepest, allowance, deepest_when = 0.0, -np.inf, None, ("", 0.0)
    over_limit_at = None  # the last cycle after the shift began with the force over the driver's limit
    now = 0.0
    for _ in range(int((preview.duration_s + 20.0) / DT)):
        now += DT
        clock["t"] = now
        if shift is None and driver.reading.force_n > 0.0:
            world.shift = shift = HeadShift(tuple(shift_m), now + after_s, over_s)
        while next_frame <= now:  # the frames taken up to now
            frame = world.render(view, next_frame)
            found = tracker.update(frame.depth_mm, frame.hair_mask, frame.K, frame.T_base_cam)
            if shift is not None and shift.start_s <= next_frame <= shift.start_s + shift.duration_s + 0.2:
                errors.append(float(np.linalg.norm(found.centre_m - frame.T_base_head[:3, 3])) if found.ok else np.nan)
            seq += 1
            inbox.append((next_frame + latency_s, _estimate(found, seq, next_frame)))
            next_frame += FRAME_DT
        while inbox and inbox[0][0] <= now:
            driver.head(inbox.pop(0)[1], now)
        driver.heartbeat(Heartbeat(source="head_shift_study", trajectory_id=preview.trajectory_id), now)
        cycle = driver.step(now)
        state = cycle.state
        if shift is not None and now >= shift.start_s:
            if passed is None and np.linalg.norm(world.head_pose(now)[:3, 3] - preview.head_centre_m) > safety.head_moved_m:
                passed = now
            peak_after = max(peak_after, state.force_n)
            if state.force_n > driver.next_force_limit():
                over_limit_at = now
            if reacted is None and state.status == "stopping":
                reacted = now
            if reacted is not None and clear is None and state.force_n == 0.0:
                clear = now
            skull = safety.limits(0.05, world.head_pose(now)[:3, 3]).skull  # the head where it truly is
            allowance = skull.allowance_m
            tool_pose = jm.forward_kinematics(np.asarray(state.q), driver.settings.tool)
            intrusion = float(skull.comb_intrusion(tool_pose[None])[0])
            if intrusion > deepest:
                deepest, deepest_when = intrusion, (state.status + (" giving way" if driver._give_way is not None else ""), now)
        ends = [e for e in cycle.events if e.event in ("done", "stopped", "rejected", "fault")]
        if ends:
            if shift is None or now < shift.start_s:
                return {"outcome": ends[0].event, "reason": ends[0].reason, "shifted": False}
            return {"outcome": ends[0].event, "reason": ends[0].reason,
                    "reacted_after_s": None if reacted is None else round(reacted - shift.start_s, 3),
                    "reacted_after_passing_s": None if reacted is None or passed is None else round(reacted - passed, 3),
                    "reacted_after_moved_s": None if reacted is None else round(reacted - shift.start_s - shift.duration_s, 3),
                    "out_of_hair_after_s": None if clear is None else round(clear - shift.start_s, 3),
                    "peak_force_after_shift_n": round(peak_after, 2),
                    "over_force_limit_after_moved_s": None if over_limit_at is None else
                    round(over_limit_at - shift.start_s - shift.duration_s, 3),
                    "deepest_skull_intrusion_mm": round(deepest * 1000, 1), "allowance_mm": round(allowance * 1000, 1),
                    "deepest_while": deepest_when[0], "deepest_after_shift_s": round(deepest_when[1] - shift.start_s, 3),
                    "tilt_deg": round(float(np.degrees(tilt_of(plan))), 1),
                    "yaw_deg": round(float(np.degrees(yaw_of(plan))), 1),
                    "estimate_error_while_moving_mm": round(float(np.nanmax(errors)) * 1000, 1) if errors else None,
                    "shift_at_s": round(shift.start_s, 2), "ran_s": round(now, 2),
                    "duration_s": round(preview.duration_s, 2)}
    return {"outcome": "timeout"}


def tilt_of(plan) -> float:
    """How far (rad) the plan's comb leans its teeth off the line it approached the hair along (the
    hair plane's normal): 0 unless a tilted frame (`PlannerSettings.tilts_rad`) won."""
    poses = plan.comb.poses
    approach = poses[plan.comb.stroke.start, :3, 3] - poses[0, :3, 3]
    approach /= max(float(np.linalg.norm(approach)), 1e-12)
    return float(np.arccos(np.clip(abs(poses[0, :3, 2] @ approach), 0.0, 1.0)))


def yaw_of(plan) -> float:
    """How far (rad) the plan's comb turns its row of teeth off square to the stroke (the median
    over its poses of the angle between tool y and the tips' direction of travel, either way): a
    few degrees unless a yawed frame (`PlannerSettings.yaws_rad`) won."""
    stroke = plan.comb.poses[plan.comb.stroke]
    travel = np.gradient(stroke[:, :3, 3], axis=0)
    travel -= np.einsum("ij,ij->i", travel, stroke[:, :3, 2])[:, None] * stroke[:, :3, 2]
    travel /= np.maximum(np.linalg.norm(travel, axis=1), 1e-12)[:, None]
    return float(np.median(np.arccos(np.clip(np.abs(np.einsum("ij,ij->i", travel, stroke[:, :3, 1])), 0.0, 1.0))))


def study(styles: list[str], views: list[str], clicks: int, shifts: list[tuple[float, float, float]], over_s: float,
          after_s: float, latency_s: float, follow: bool = True) -> dict:
    from sim_world.head import HeadParams
    from sim_world.style import HairStyle
    from sim_world.world import World

    safety = SafetySettings(follow_head=True)
    if not follow:
        safety = SafetySettings(follow_head=True, shift_stroke_from_m=safety.head_moved_m)
    mount = HeadParams().pose()
    runs, refused, planned = [], [], 0
    for style in styles:
        hair = HairStyle.parse(style)
        still = World(hair, seed=0, motion=0.0, cameras_around=mount)
        person = World(hair, seed=0, motion=1.0, cameras_around=mount)
        for view in views:
            ref = still.render(view, 0.0)
            reference = HeadReference(ref.depth_mm, ref.hair_mask, ref.K, ref.T_base_cam, safety.head_centre)
            head, _, _ = estimate_head(HeadTracker(reference), person, view)
            centre, why = safety.head_to_plan(head, 0.0)
            if centre is None:
                refused.append(f"{style} {view}: {why}")
                continue
            plans = plans_for(person, clicks, limits=safety.limits(0.05, centre), views=(view,))
            planned += len(plans)
            for shift in shifts:
                for plan in plans:
                    run = run_shifted(person, plan, head, HeadTracker(reference), view, safety, shift, over_s, after_s,
                                      latency_s)
                    runs.append(run | {"style": style, "view": view, "shift_m": list(shift)})
            person.shift = None
    shifted = [r for r in runs if r.get("shifted", True) and r["outcome"] != "timeout"]

    def most(key: str) -> float | None:
        values = [r[key] for r in shifted if r.get(key) is not None]
        return max(values) if values else None

    return {"styles": styles, "views": views, "shifts_m": [list(s) for s in shifts], "over_s": over_s,
            "after_s": after_s, "latency_s": latency_s, "head_moved_m": safety.head_moved_m,
            "stroke_follows_from_m": safety.shift_stroke_from_m if follow else None, "ok_plans": planned,
            "refused": refused, "runs": len(runs), "shifted_mid_stroke": len(shifted),
            "reacted": sum(r["reacted_after_s"] is not None for r in shifted),
            "done": sum(r["outcome"] == "done" for r in shifted),
            "followed_the_head": sum("followed the head" in r["reason"] for r in shifted),
            "reacted_after_shift_began_s_max": most("reacted_after_s"),
            "reacted_after_head_passed_head_moved_m_s_max": most("reacted_after_passing_s"),
            "reacted_after_head_moved_all_the_way_s_max": most("reacted_after_moved_s"),
            "deepest_skull_intrusion_mm_max": most("deepest_skull_intrusion_mm"),
            "allowance_mm": shifted[0]["allowance_mm"] if shifted else None,
            "peak_force_after_shift_n_max": most("peak_force_after_shift_n"),
            "over_force_limit_after_moved_s_max": most("over_force_limit_after_moved_s"),
            "estimate_error_while_moving_mm_max": most("estimate_error_while_moving_mm"),
            "every_run": runs}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--styles", default="medium-wavy")
    parser.add_argument("--views", default="left")
    parser.add_argument("--clicks", type=int, default=6)
    parser.add_argument("--shifts", default="0,0.03,0", help="m, base frame (x,y,z; semicolon-separated)")
    parser.add_argument("--over", type=float, default=0.3, help="s the shift takes")
    parser.add_argument("--after", type=float, default=1.0, help="s after the comb first touches the hair")
    parser.add_argument("--latency", type=float, default=0.07, help="s from a frame to its estimate at the driver")
    parser.add_argument("--no-follow", action="store_true", help="the rest of a stroke does not follow a small move")
    parser.add_argument("--runs", action="store_true", help="print every run too")
    args = parser.parse_args(argv)
    result = study(args.styles.split(","), args.views.split(","), args.clicks, parse_offsets(args.shifts), args.over,
                   args.after, args.latency, not args.no_follow)
    if not args.runs:
        result.pop("every_run")
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
