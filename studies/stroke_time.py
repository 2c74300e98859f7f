"""Where a stroke's time goes (issue 26: strokes of 12-25 s from Accept to done, asked <= 8 s).

The clicks of `studies.click_study` on the simulated default (a still person), planned as the
trajectory service plans them. A trajectory rests at the arm's start, the ready pose when it
goes through it, and the top of the approach; its pieces are the transit (everything before the
approach) and then the approach, the stroke and the retreat, timed as one piece and told apart
here by where the comb passes the stroke's ends. Printed per piece, over the ok plans: the median seconds and share of the
duration; for the stroke, what its length would take at the comb speed alone, its mean comb
speed, the largest share of their speed and acceleration limits the joints use along it, and a
lower bound on its time: the same joint path, time-optimal under those limits (`optimal_time`).

    python -m studies.stroke_time [--clicks 8] [--views left,right] [--start home|ready|chain] [--json]
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from common.hair_plane import fit_hair_plane, hair_points
from common.jaco import model as jm
from common.jaco.safety_settings import SafetySettings
from common.jaco.timing import TimingSettings, path_spline
from services.planner.frame_planner import DEFAULT_MAX_STROKE_M, DepthView, FramePlanner
from services.planner.plan_result import PlanError
from services.trajectory.comb_poses import StrokeGeometry
from services.trajectory.depth_lookup import MissingDepthError
from services.trajectory.ready import ready_configuration
from services.trajectory.stroke_plan import PlannerSettings, fallback_seeds, plan_stroke, timed_within
from sim_world.clicks import sample_clicks
from studies.click_study import COMB_SPEED_M_S, render_views

PIECES = ("transit", "approach", "stroke", "retreat")


def rests(dq: np.ndarray) -> np.ndarray:
    """Sample indices where the arm is at rest between moves (and the first and last)."""
    still = np.max(np.abs(dq), axis=1) < 1e-9
    idx = np.nonzero(still)[0]
    keep = [i for i in idx if i in (0, len(dq) - 1) or not (still[i - 1] and still[i + 1])]
    return np.unique(keep)


def breakdown(trajectory, tool: jm.Tool, joints: jm.JointLimits, stroke_ends: np.ndarray) -> dict[str, float]:
    """Seconds per piece, and for the stroke its comb-speed-only time and its joint-bound share.

    The approach, stroke and retreat are one rest-to-rest piece (the last); it is split where the
    comb passes nearest the stroke's first and last tips, `stroke_ends` (2, 3), base frame."""
    times, dq = trajectory.times, trajectory.dq
    corners = rests(dq)
    # Joined pieces share their rest sample; a piece that barely moves can leave two rests adjacent.
    spans = [(a, b) for a, b in zip(corners[:-1], corners[1:]) if b - a > 1]
    if not spans:
        return {}
    first, last = spans[-1]
    tips = trajectory.comb_poses[:, :3, 3]
    enter = first + int(np.argmin(np.linalg.norm(tips[first:last + 1] - stroke_ends[0], axis=1)))
    leave = enter + int(np.argmin(np.linalg.norm(tips[enter:last + 1] - stroke_ends[1], axis=1)))
    out = {"transit": float(times[first] - times[0]), "approach": float(times[enter] - times[first]),
           "stroke": float(times[leave] - times[enter]), "retreat": float(times[last] - times[leave])}
    length = float(np.sum(np.linalg.norm(np.diff(tips[enter:leave + 1], axis=0), axis=1)))
    out["stroke_at_comb_speed"] = length / COMB_SPEED_M_S
    out["stroke_comb_speed_mean"] = length / out["stroke"]
    # How much of the joints' limits the stroke uses at its peak: well under 1 means the timing, not a limit, sets its pace.
    out["stroke_joint_speed_use"] = float(np.max(np.abs(dq[enter:leave]) / joints.velocity))
    out["stroke_joint_accel_use"] = float(np.max(np.abs(trajectory.ddq[enter:leave]) / joints.acceleration))
    return out


def optimal_time(spline, tool: jm.Tool, limits: jm.JointLimits, settings: TimingSettings, per_segment: int = 20) -> float:
    """A lower bound on the time along `spline` from rest to rest: time-optimal under the joints'
    speed and acceleration limits and the comb's speed limit, jerk left unlimited (the classic
    phase-plane integration: the speed limit curve, then forward and backward passes at the
    largest acceleration the joints allow there)."""
    u = np.linspace(0.0, spline.length, spline.segments * per_segment + 1)
    du = u[1] - u[0]
    q1, q2 = spline(u, 1), spline(u, 2)
    comb = jm.forward_kinematics(spline(u), tool)[:, :3, 3]
    rate = np.linalg.norm(np.gradient(comb, du, axis=0), axis=1)
    v, a = limits.velocity, limits.acceleration
    with np.errstate(divide="ignore", invalid="ignore"):
        # speed limits on u': joint speed, comb speed, and the speed at which following the
        # path's bend alone (q'' u'^2) takes each joint's whole acceleration
        ceiling = np.minimum.reduce([np.min(v / np.abs(q1), axis=1), settings.speed_limit(comb) / np.maximum(rate, 1e-12),
                                     np.min(np.sqrt(a / np.abs(q2)), axis=1)]) ** 2

    def accel_range(k: int, x: float) -> tuple[float, float]:
        """The path acceleration u'' the joints allow at grid point k moving at u'^2 = x."""
        moving = np.abs(q1[k]) > 1e-12
        ends = np.stack([(-a - q2[k] * x), (a - q2[k] * x)])[:, moving] / q1[k][moving]
        return float(np.max(np.min(ends, axis=0))), float(np.min(np.max(ends, axis=0)))

    forward, backward = np.zeros(len(u)), np.zeros(len(u))
    for k in range(len(u) - 1):
        forward[k + 1] = min(ceiling[k + 1], max(0.0, forward[k] + 2 * du * max(accel_range(k, forward[k])[1], 0.0)))
    for k in range(len(u) - 1, 0, -1):
        backward[k - 1] = min(ceiling[k - 1], max(0.0, backward[k] - 2 * du * min(accel_range(k, backward[k])[0], 0.0)))
    speed = np.sqrt(np.minimum(forward, backward))
    return float(np.sum(du / np.maximum(0.5 * (speed[1:] + speed[:-1]), 1e-12)))


def run(clicks: int, views: tuple[str, ...], start: str) -> list[dict]:
    chain = start == "chain"
    safety = SafetySettings()
    settings = PlannerSettings(geometry=StrokeGeometry(comb_depth_m=safety.comb_depth_m))
    limits = safety.limits(COMB_SPEED_M_S)
    rows = []
    rng = np.random.default_rng(0)
    for frame in render_views("medium-wavy", 0, tuple(safety.head_centre), views).values():
        plane = fit_hair_plane(hair_points(frame.hair_mask, frame.depth_mm, frame.K, 0.001))
        q_start = jm.HOME_Q
        if start in ("ready", "chain"):
            seeds = np.vstack([jm.HOME_Q, fallback_seeds(settings.fallback_seeds, settings.joints)])
            q_start = ready_configuration(plane.in_base(frame.T_base_cam)[1], jm.HOME_Q, limits, seeds, settings.tool,
                                          settings.ik, settings.timing)
        planner = FramePlanner(frame.rgb, frame.hair_mask, DepthView(frame.depth_mm.astype(np.float32) * 0.001, frame.K),
                               max_stroke_m=DEFAULT_MAX_STROKE_M)
        for click in sample_clicks(frame.hair_mask, clicks, rng):
            try:
                pixels = planner.plan((float(click[0]), float(click[1])), "image").points
                plan = plan_stroke(pixels, frame.depth_mm, frame.K, frame.T_base_cam, plane, q_start, limits, settings)
            except (PlanError, MissingDepthError):
                continue
            ends = plan.comb.poses[[plan.comb.stroke.start, plan.comb.stroke.stop - 1], :3, 3]
            if plan.ok and (parts := breakdown(plan.trajectory, settings.tool, settings.joints, ends)):
                if chain:  # the next click starts where this stroke ended, as strokes in a row do
                    q_start = plan.trajectory.q[-1]
                timing = timed_within(settings, limits).timing
                spline = path_spline(plan.ik.q[plan.comb.stroke], settings.tool, settings.joints, timing)
                parts["stroke_optimal"] = optimal_time(spline, settings.tool, settings.joints, timing)
                rows.append({"view": frame.view, "click": [int(click[0]), int(click[1])], "duration_s": float(plan.trajectory.duration), **parts})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--clicks", type=int, default=8, help="clicks per view")
    parser.add_argument("--views", default="left,right")
    parser.add_argument("--start", choices=("home", "ready", "chain"), default="home",
                        help="the arm's joints when the click comes (chain: from ready, then where the last ok stroke ended)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rows = run(args.clicks, tuple(args.views.split(",")), args.start)
    if args.json:
        print(json.dumps(rows, indent=2))
    if not rows:
        print("no ok plan")
        return
    total = np.median([r["duration_s"] for r in rows])
    print(f"{len(rows)} ok plans from {args.start}; median duration {total:.1f} s")
    for piece in PIECES:
        values = [r[piece] for r in rows]
        share = np.median([r[piece] / r["duration_s"] for r in rows])
        print(f"  {piece:<9} median {np.median(values):5.1f} s  ({share:.0%} of the duration; max {np.max(values):.1f} s)")
    med = {k: np.median([r[k] for r in rows]) for k in ("stroke_at_comb_speed", "stroke_comb_speed_mean", "stroke_optimal",
                                                          "stroke_joint_speed_use", "stroke_joint_accel_use")}
    ratio = np.median([r["stroke"] / r["stroke_optimal"] for r in rows])
    print(f"  the stroke at the comb speed alone: median {med['stroke_at_comb_speed']:.1f} s; its mean comb speed "
          f"{med['stroke_comb_speed_mean']:.3f} m/s (limit {COMB_SPEED_M_S}); at its peak the joints use "
          f"{med['stroke_joint_speed_use']:.0%} of their speed and {med['stroke_joint_accel_use']:.0%} of their acceleration limits")
    print(f"  the same joint path of the stroke, time-optimal under the speed and acceleration limits (jerk free): "
          f"median {med['stroke_optimal']:.1f} s; the timed stroke takes {ratio:.1f}x that (median)")


if __name__ == "__main__":
    main()
