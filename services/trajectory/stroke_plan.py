"""From a pixel path to a validated, timed JACO trajectory: the trajectory service's pure pipeline.

pixel path + depth + hair plane -> comb poses (`comb_poses`) -> IK along them with a choice of
arm configuration (below) -> timing (`timing`) -> validation (`limits`). Nothing here talks to
the bus; the service (main.py) feeds it and publishes what it returns.

Choosing the arm configuration ("branch"): a 6-joint arm reaches most poses in several ways
(elbow, wrist), and the comb is symmetric about its teeth, so each stroke can also be combed with
the frame turned by pi (`comb_poses.turned_half`); and the comb's pose need not be exact, so when
no start reaches the ideal pose, the same again with the comb tilted about the stroke's direction
(`PlannerSettings.tilts_rad`, `comb_poses.tilted`), and then turned about its teeth
(`PlannerSettings.yaws_rad`, `comb_poses.yawed`), each only as far as `safe_turns` allows. IK seeded from the arm's current state picks
the branch nearest to it; it is kept if the whole path is reachable and the Jacobian's smallest
singular value stays above `min_singular_value` along it (away from the wrist singularity, where
joints 4 and 6 would have to spin and the stroke would crawl). Otherwise the first poses of the
branches that won this side's earlier plans from the same rest position seed the IK (remembered
in the `ReadyCache`: nearby strokes on one side share a branch, and finding it again from the
seeds was the costliest IK of a plan), then the ready configuration of this side of the head
(`ready.py`), then a fixed set of seeds spread over the joint ranges (continuous joints unwrapped
toward the current state), and then the reachable but poorly conditioned branches, best
conditioned first. Each reachable branch is timed and
validated in turn, first with a straight joint move from the current state to the approach, then
(if that leaves the workspace box or crosses the head) through the ready configuration; of the
first that passes and the next `PlannerSettings.more_branches` branches, the fastest is the plan. The ready configuration is computed only when needed (~0.1-0.3 s)
and kept in a `ReadyCache` that the caller may share across clicks.

Work is shared where the outcome is known to be the same: each rest-to-rest piece (the transit;
approach, stroke and retreat as one) is timed once per plan (a branch's approach-stroke-retreat
serves both of its transits; the move to the ready pose is timed once per cache), and every candidate
is validated in full by `limits.validate`. Before any timing, each branch's joint path and each
transit's straight joint line are screened with the validator's per-pose checks
(`limits.pose_violations`): timing is most of a plan's time, and a joint path that leaves the
workspace box or crosses the head does so after timing too. The branches of each kind of start
(current, remembered, ready, fallback seeds), both frames of each, are solved as one IK problem
(`solve_paths`): numpy's per-call overhead makes a batch of a few cost about what one does. When
a candidate fails one of the validator's per-sample checks (joint range, comb speed, workspace,
head, body, skull, face: they judge each sample or pair of neighbouring samples alone) at a sample of
the approach, stroke or retreat, every trajectory through that branch fails it too, so its other
transit is not tried.
`PlanProfile` records where the time went.
"""

from __future__ import annotations

import contextlib
import functools
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace

import numpy as np

from common.hair_plane import HairPlane
from common.jaco import model as jm
from common.jaco.inverse_kinematics import IKSettings, PathIK, finish_paths, solve_batch, solve_paths
from common.jaco.limits import SafetyLimits, Violation, ViolationKind, pose_violations, validate
from common.jaco.timing import TimedTrajectory, TimingSettings, densify, join_pieces, time_piece
from services.trajectory.comb_poses import CombPoses, StrokeGeometry, comb_poses, tilted, turned_half, yawed
from services.trajectory.ready import ReadyCache

# The validator's checks that judge each sample (or pair of neighbouring samples) on its own: a
# piece that fails one alone fails it inside any trajectory. (Derivatives are not among them: at a
# piece's ends they depend on its neighbours; the duration depends on the whole.)
_PER_SAMPLE = frozenset({ViolationKind.JOINT_RANGE, ViolationKind.COMB_SPEED, ViolationKind.WORKSPACE,
                         ViolationKind.HEAD_KEEP_OUT, ViolationKind.BODY_KEEP_OUT, ViolationKind.SKULL_KEEP_OUT,
                         ViolationKind.FACE_KEEP_OUT})


@dataclass(frozen=True, kw_only=True)
class PlannerSettings:
    tool: jm.Tool = field(default_factory=jm.comb_tool)
    joints: jm.JointLimits = field(default_factory=jm.JointLimits)
    geometry: StrokeGeometry = field(default_factory=StrokeGeometry)
    ik: IKSettings = field(default_factory=IKSettings)
    timing: TimingSettings = field(default_factory=TimingSettings)
    min_singular_value: float = 0.01  # of the tool Jacobian, see the module docstring
    fallback_seeds: int = 32
    max_branches: int = 6  # distinct branches tried per comb frame when the current state's fails
    # Tilts about the stroke's direction the comb may take (`comb_poses.tilted`), tried once the
    # ideal pose has failed from every start (`branches`), and only those that bring the comb no
    # nearer the skull than the ideal pose (`safe_turns`: unchecked, a 15 degree tilt took the
    # head-shift study's comb 7.1 mm into the moved head's skull). The can-start region's probes of
    # the default scene's still left and right views (78 and 77 cells): ok 15 -> 20 and 20 -> 46
    # with +-15 and +-30 degrees (a throwaway script over `start_grid.probe_paths`, 25 Dec).
    tilts_rad: tuple[float, ...] = (0.26, -0.26, 0.52, -0.52)
    # Turns of the comb about its teeth (`comb_poses.yawed`), tried once the ideal and tilted poses
    # have failed, on the same terms. Off: of the default scene's still left view's 63 region
    # probes, planned from HOME, ok 26 -> 46 with +-20 degrees (a throwaway script over
    # `start_grid.probe_paths`, 25 Dec), but in the head-shift study one of the strokes only a yaw
    # reached went 5.7 mm into the moved head's skull (allowance 3 mm; `yaw_deg` in its runs).
    # Neither a check against the skull moved 2-3 cm, nor a give-way that holds the comb's tilt or
    # goes at 0.1 m/s, kept it out: the stroke lies on the side of the head that moved into it, and
    # un-turned strokes there do the same (the right view's along -y: 7.0 mm, services/arm_jaco/
    # README.md), so the cause is a head that outruns the arm, not the turn; it stays off while the
    # head-shift test's case would fail with it. (0.35, -0.35) turns it on. Session 24, with the
    # head looked ahead to (arm_jaco's head_motion.py): the left view's yes probes 20 -> 31 of 77,
    # but clicks along their checked paths 1-8 s later passed less often (51/63 -> 45/62,
    # `studies.region_truth`), and in the head-shift test a 1.2 cm shift took a stroke 7.3 mm in.
    yaws_rad: tuple[float, ...] = ()
    # When the whole path cannot be combed and what fails first lies along the stroke, the stroke
    # is cut `cut_before_m` of hair short of it and planned again (`plan_stroke`), up to
    # `max_cuts` times, each twice as far short of what failed as the one before (the path's points
    # are ~1 cm apart, and what fails first is often the last of them), while at least
    # `shortest_stroke_m` of it is left (0 turns it off).
    shortest_stroke_m: float = 0.06
    cut_before_m: float = 0.01
    max_cuts: int = 3
    # After the first branch whose trajectory passes, up to this many more reachable branches are
    # timed and validated, and the fastest plan is kept: the first to pass is the one IK found
    # nearest the arm's state, which is not the quickest to get to when that branch flips the
    # elbow or the wrist on the way (transits up to 21 s, strokes in a row: studies.stroke_time
    # --start chain). 0: the first that passes (what the can-start region's probes need).
    more_branches: int = 2


def timed_within(settings: PlannerSettings, limits: SafetyLimits) -> PlannerSettings:
    """`settings` timing trajectories to `limits`' comb speed and speed zone: what the validator
    (and the driver) will allow, no slower."""
    timing = replace(settings.timing, comb_speed_m_s=limits.comb_speed_m_s, speed_zone=limits.speed_zone)
    return replace(settings, timing=timing)


@dataclass
class PlanProfile:
    """Where one plan's time went: wall ms and this thread's CPU ms per stage (exclusive: a stage
    nested inside another counts in its own entry only; on a loaded machine wall exceeds CPU),
    how often each stage ran, and which candidate won."""

    ms: dict[str, float] = field(default_factory=dict)
    cpu_ms: dict[str, float] = field(default_factory=dict)
    calls: dict[str, int] = field(default_factory=dict)
    branches: int = 0  # IK branches offered to timing and validation
    ik_log: list[str] = field(default_factory=list)  # each IK solve: where it started, what came of it
    attempts: list[str] = field(default_factory=list)  # each trajectory validated: branch, transit, verdict
    won: str = ""  # e.g. "branch 2, via ready"; "" when no plan passed
    _open: list[np.ndarray] = field(default_factory=list, repr=False)

    @contextlib.contextmanager
    def stage(self, name: str) -> Iterator[None]:
        began = np.array([time.perf_counter(), time.thread_time()])
        self._open.append(np.zeros(2))
        try:
            yield
        finally:
            spent = np.array([time.perf_counter(), time.thread_time()]) - began
            nested = self._open.pop()
            if self._open:
                self._open[-1] += spent
            wall, cpu = (spent - nested) * 1e3
            self.ms[name] = self.ms.get(name, 0.0) + wall
            self.cpu_ms[name] = self.cpu_ms.get(name, 0.0) + cpu
            self.calls[name] = self.calls.get(name, 0) + 1

    def summary(self) -> str:
        """One line for a log: total wall ms, then each stage's wall ms and calls; CPU ms; the outcome."""
        stages = ", ".join(f"{name} {ms:.0f} ms/{self.calls[name]}" for name, ms in self.ms.items())
        return (f"{sum(self.ms.values()):.0f} ms ({stages}); CPU {sum(self.cpu_ms.values()):.0f} ms; "
                f"{self.branches} branches; {self.won or 'none passed'}")


@dataclass(frozen=True)
class StrokePlan:
    """What the planner made of one request. `ok` only when the trajectory may be offered."""

    comb: CombPoses  # the targets actually used (turned by pi if that branch won)
    ik: PathIK
    trajectory: TimedTrajectory | None
    violations: tuple[Violation, ...]
    profile: PlanProfile = field(default_factory=PlanProfile, compare=False)
    whole: StrokePlan | None = field(default=None, compare=False, repr=False)  # a cut plan: the whole path's, which failed

    @property
    def ok(self) -> bool:
        return self.ik.reachable and self.trajectory is not None and not self.violations


def fallback_seeds(count: int, joints: jm.JointLimits) -> np.ndarray:
    """`count` fixed joint configurations (HOME first) spread over the joint ranges (rad)."""
    rng = np.random.default_rng(20240607)  # fixed: the same request always gets the same plan
    lower = np.where(joints.bounded, joints.lower, 0.0)
    upper = np.where(joints.bounded, joints.upper, 2 * np.pi)
    seeds = lower + (upper - lower) * rng.random((count, jm.N_JOINTS))
    seeds[0] = jm.HOME_Q
    return seeds


def _conditioning(q: np.ndarray, tool: jm.Tool) -> float:
    """Smallest singular value of the tool Jacobian along the path."""
    J, _ = jm.jacobian(q, tool)
    return float(np.min(np.linalg.svd(J, compute_uv=False)[:, -1]))


def branches(
    poses: np.ndarray,
    q_current: np.ndarray,
    settings: PlannerSettings,
    preferred: Callable[[], tuple[np.ndarray, ...]] = tuple,
    profile: PlanProfile | None = None,
    unreachable: list[tuple[np.ndarray, PathIK]] | None = None,
    remembered: tuple[np.ndarray, ...] = (),
) -> Iterator[tuple[np.ndarray, PathIK, str]]:
    """Reachable candidate (targets, IK, origin) triples, best first; see the module docstring.
    `origin`: where the branch's IK started ("current", "remembered", "ready", "seed").

    Yields reachable, well-conditioned branches from the current state, then from the `remembered`
    starts, then from the seeds that `preferred()` returns (called only once those are used up: the
    ready configuration costs ~0.1-0.3 s), then from the fallback seeds (nearest first), then the
    remaining reachable ones by conditioning. An unreachable branch's IK stops at its first failed
    pose; (targets, that IK) of each go to `unreachable`, in order, for `closest_unreachable`.
    `profile` gets the IK time ("ik").
    """
    profile = profile or PlanProfile()
    # The ideal pose and its half turn through every set of starts first; the tilted ones only if none of those will do.
    groups = [(poses, turned_half(poses))]
    for turn, angles in ((tilted, settings.tilts_rad), (yawed, settings.yaws_rad)):
        groups += [tuple(f for a in angles for f in (turn(poses, a), turned_half(turn(poses, a))))] if angles else []
    weak: list[tuple[float, np.ndarray, PathIK, str]] = []
    unreachable = [] if unreachable is None else unreachable

    def tier(paths: list[np.ndarray], starts: list[np.ndarray], origin: str) -> Iterator[tuple[np.ndarray, PathIK, str]]:
        """The good ones of `paths` each solved from its start, all at once (`solve_paths`: for
        numpy's per-call overhead a batch of a few branches costs about what one does)."""
        if not paths:
            return
        with profile.stage("ik"):
            results = solve_paths(paths, np.array(starts), settings.tool, settings.joints, settings.ik)
        for targets, result in zip(paths, results):
            if result := judged(targets, result, origin):
                yield targets, result, origin

    def both_frames(frames: tuple[np.ndarray, ...], starts: tuple[np.ndarray, ...], origin: str) -> Iterator[tuple[np.ndarray, PathIK, str]]:
        return tier([f for _ in starts for f in frames], [s for s in starts for _ in frames], origin)

    def judged(targets: np.ndarray, result: PathIK, origin: str) -> PathIK | None:
        if not result.reachable:
            unreachable.append((targets, result))
            profile.ik_log.append(f"{origin}: unreachable from pose {result.failures[0].index}")
            return None
        conditioning = _conditioning(result.q, settings.tool)
        if conditioning >= settings.min_singular_value:
            profile.ik_log.append(f"{origin}: offered")
            return result
        weak.append((conditioning, targets, result, origin))
        profile.ik_log.append(f"{origin}: weak")
        return None

    for frames in groups:
        yield from both_frames(frames, (q_current,), "current")
        yield from both_frames(frames, remembered, "remembered")
        yield from both_frames(frames, preferred(), "ready")
        seeds = fallback_seeds(settings.fallback_seeds, settings.joints)
        continuous = ~settings.joints.bounded
        # Both frames' first pose from every seed in one batch (the seeds' slow convergence across the
        # joint ranges makes it the costliest IK of a plan; one batch costs little more than half).
        with profile.stage("ik"):
            first = np.concatenate([np.repeat(f[:1], len(seeds), axis=0) for f in frames])
            solved = solve_batch(first, np.tile(seeds, (len(frames), 1)), settings.tool, settings.joints, settings.ik)
        paths, starts = [], []
        for k, targets in enumerate(frames):
            q, pos_err, rot_err = (a[k * len(seeds) : (k + 1) * len(seeds)] for a in solved[:3])
            found = q[(pos_err < settings.ik.position_tolerance_m) & (rot_err < settings.ik.orientation_tolerance_rad)]
            # Unwrap continuous joints toward the current state, then try the nearest distinct ones.
            found = np.where(continuous, found - np.round((found - q_current) / (2 * np.pi)) * 2 * np.pi, found)
            distinct: list[np.ndarray] = []
            for start in found[np.argsort(np.max(np.abs(found - q_current), axis=1))]:
                if len(distinct) == settings.max_branches:
                    break
                if all(np.max(np.abs(start - other)) > 0.2 for other in distinct):
                    distinct.append(start)
            paths += [targets] * len(distinct)
            starts += distinct
        # All at once: in one batch the seeds cost about two solved one by one (most are unreachable).
        yield from tier(paths, starts, "seed")
    for _, targets, result, origin in sorted(weak, key=lambda item: -item[0]):
        yield targets, result, origin


def closest_unreachable(
    attempts: list[tuple[np.ndarray, PathIK]], profile: PlanProfile | None = None,
) -> tuple[np.ndarray, PathIK]:
    """Of `branches`' unreachable attempts (targets, IK stopped at the first failure), the one with
    the fewest failed poses (the first among equals), walked to the end: the report of a stroke no
    branch reaches. Each attempt's batch solve is reused, not repeated, and those not yet solved
    are solved together (`finish_paths`)."""
    assert attempts, "no attempt to report on"
    with (profile or PlanProfile()).stage("ik"):
        finished = finish_paths([stopped for _, stopped in attempts])
    best = min(range(len(attempts)), key=lambda k: len(finished[k].failures))  # the first among equals
    return attempts[best][0], finished[best]


TILT_DEPTH_SLACK_M = 0.001  # a turned comb may reach this much deeper towards the skull than the ideal one


def safe_turns(comb: CombPoses, angles_rad: tuple[float, ...], safety: SafetyLimits,
               turn: Callable[[np.ndarray, float], np.ndarray] = tilted) -> tuple[float, ...]:
    """The angles by which `turn` (`tilted`, `yawed`) may turn the comb: those that bring it no
    nearer the skull along the stroke than the ideal pose does (within TILT_DEPTH_SLACK_M).
    Tilting about the stroke lowers one end of the teeth's row: both pass the skull keep-out as
    planned, but the tilted comb's margin to a head that moves into it was smaller (the head-shift
    study: 5.6-7.1 mm into the moved head's skull with a 15 degree tilt, against at most -2.0 mm
    untilted), so a turn may not spend that margin."""
    if not angles_rad or safety.skull is None:
        return angles_rad
    stroke = comb.poses[comb.stroke]
    deepest = float(np.max(safety.skull.comb_intrusion(stroke)))
    return tuple(a for a in angles_rad if float(np.max(safety.skull.comb_intrusion(turn(stroke, a)))) <= deepest + TILT_DEPTH_SLACK_M)


def plan_stroke(
    pixels: np.ndarray,
    depth_mm: np.ndarray,
    K: np.ndarray,
    T_base_cam: np.ndarray,
    plane: HairPlane,
    q_current: np.ndarray,
    safety: SafetyLimits,
    settings: PlannerSettings | None = None,
    ready: ReadyCache | None = None,
) -> StrokePlan:
    """Plan one stroke along `pixels` (N, 2) from the arm's current joint angles q_current (6,).

    Where the whole path cannot be combed but its first part can (the stroke runs on past a
    joint's limit, out of reach, or toward the shoulders), the plan is of that first part: the
    stroke is cut short of the first pose that fails (`PlannerSettings.shortest_stroke_m`), and
    its `comb` is the shorter stroke's (the preview shows the comb's poses) and its `whole` the
    whole path's plan, whose refusal says why (the preview's reason says it too).
    `ready`: ready configurations found before (share one across clicks); a fresh one if None.
    Raises `depth_lookup.MissingDepthError` when path pixels have no depth nearby. Otherwise
    always returns a plan: `ok`, or with the IK report / violations that say why not (the whole
    path's, when no shorter stroke passed either).
    """
    settings = settings or PlannerSettings()
    pixels = np.asarray(pixels, dtype=np.float64)
    profile = PlanProfile()
    with profile.stage("comb_poses"):
        comb = comb_poses(pixels, depth_mm, K, T_base_cam, plane, settings.geometry, safety.skull)
    whole = plan = plan_poses(comb, q_current, safety, settings, ready, profile)
    for cuts in range(settings.max_cuts):
        if plan.ok or (keep := _cut(plan, settings, safety, settings.cut_before_m * 2**cuts)) is None:
            break
        profile.attempts.append(f"cut to {keep} of {len(pixels)} path points")
        with profile.stage("comb_poses"):
            comb = comb_poses(pixels[:keep], depth_mm, K, T_base_cam, plane, settings.geometry, safety.skull)
        plan = plan_poses(comb, q_current, safety, settings, ready, profile)
    return replace(plan, whole=whole) if plan.ok and plan is not whole else whole


def _cut(plan: StrokePlan, settings: PlannerSettings, safety: SafetyLimits, before_m: float) -> int | None:
    """How many of the plan's path points a shorter stroke keeps: those at least `before_m` of
    hair before the first comb pose that failed (out of reach, or its arm configuration fails a
    per-pose check; one on the retreat line counts as at the stroke's end, where the comb lifts
    out: of 5 clicks inside the region that failed on the left view, 2 failed only at the
    retreat's top, `hairbot bench region`, 25 Dec), or None where that leaves less than
    `shortest_stroke_m` of stroke, or no comb pose after the approach failed (e.g. only the
    transit did)."""
    if settings.shortest_stroke_m <= 0:
        return None
    if plan.ik.failures:
        first = min(r.index for r in plan.ik.failures)
    else:  # a violation reports its worst sample: find the first pose that fails, pose by pose
        first = next((i for i, q in enumerate(plan.ik.q) if pose_violations(q[None], settings.tool, safety)), None)
        if first is None:
            return None
    surface, stroke = plan.comb.surface_points, plan.comb.stroke
    if first < stroke.start:  # the approach: a shorter stroke comes down there too
        return None
    if first >= stroke.stop:  # the retreat: a shorter stroke lifts out before the end
        nearest = len(surface) - 1
    else:
        gaps = np.linalg.norm(surface - plan.comb.poses[first, :3, 3], axis=1)
        nearest = int(np.argmin(gaps))
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(surface, axis=0), axis=1))])
    keep = int(np.searchsorted(arc, arc[nearest] - before_m, side="right"))
    return keep if keep >= 2 and arc[keep - 1] >= settings.shortest_stroke_m else None


def plan_poses(
    comb: CombPoses, q_current: np.ndarray, safety: SafetyLimits, settings: PlannerSettings | None = None,
    ready: ReadyCache | None = None, profile: PlanProfile | None = None,
) -> StrokePlan:
    """Plan the comb poses of one stroke (approach, stroke, retreat) from joint angles q_current (6,),
    timed to `safety`'s comb speed and speed zone (`timed_within`)."""
    settings = timed_within(settings or PlannerSettings(), safety)
    q_current = np.asarray(q_current, dtype=np.float64)
    ready = ready if ready is not None else ReadyCache()
    profile = profile or PlanProfile()
    pieces: dict[bytes, tuple[np.ndarray, ...]] = {}
    outward = -comb.poses[0, :3, 2]  # the side of the head: the hair plane's normal, as every comb pose faces

    @functools.cache
    def ready_seeds() -> tuple[np.ndarray, ...]:
        """The ready configuration of this side of the head (ready.py), or nothing; on first use."""
        with profile.stage("ready"):
            found = ready.configuration(outward, q_current, safety,
                                        fallback_seeds(settings.fallback_seeds, settings.joints),
                                        settings.tool, settings.ik, settings.timing)
        return () if found is None else (found,)

    def piece(waypoints: np.ndarray) -> tuple[np.ndarray, ...]:
        """One rest-to-rest piece, timed once per plan."""
        key = waypoints.tobytes()
        if key not in pieces:
            with profile.stage("timing"):
                pieces[key] = time_piece(waypoints, settings.tool, settings.joints, settings.timing)
        return pieces[key]

    def to_ready(via: np.ndarray) -> tuple[np.ndarray, ...]:
        with profile.stage("timing"):
            return ready.move(q_current, via, settings.tool, settings.joints, settings.timing)

    def vias() -> Iterator[np.ndarray | None]:
        yield None  # straight from the current state to the approach
        yield from ready_seeds()

    def screen(waypoints: np.ndarray) -> tuple[Violation, ...]:
        """The per-pose checks on an untimed joint path, densified as timing densifies it."""
        with profile.stage("screen"):
            return tuple(pose_violations(densify(waypoints), settings.tool, safety))

    best: StrokePlan | None = None
    unreachable: list[tuple[np.ndarray, PathIK]] = []

    def refused(plan: StrokePlan, attempt: str, seen: tuple[Violation, ...], note: str = "") -> None:
        """Note a failed attempt (`seen`: what it violated); keep the plan as the report if it has the fewest violations."""
        nonlocal best
        profile.attempts.append(f"{attempt}: " + "+".join(sorted({v.kind.value for v in seen})) + note)
        if best is None or len(plan.violations) < len(best.violations):
            best = plan

    tolerant = replace(settings, tilts_rad=safe_turns(comb, settings.tilts_rad, safety),
                       yaws_rad=safe_turns(comb, settings.yaws_rad, safety, yawed))
    fastest: tuple[StrokePlan, str, str] | None = None  # the fastest that passed: (plan, attempt, origin)
    passed_at = 0  # how many branches had been tried when the first passed

    def enough() -> bool:
        """Whether enough branches were tried since one passed (asked before the next one's IK)."""
        return fastest is not None and profile.branches >= passed_at + settings.more_branches

    for targets, ik, origin in branches(comb.poses, q_current, tolerant, ready_seeds, profile, unreachable,
                                        ready.wins(outward, q_current)):
        profile.branches += 1
        used = CombPoses(targets, comb.stroke, comb.surface_points, comb.filled)
        q = ik.q
        # Screen before timing (the costliest stage): the timed path follows these waypoints, so
        # a branch whose approach, stroke or retreat fails a per-pose check fails with any transit.
        if blocked := screen(q):
            refused(StrokePlan(used, ik, None, blocked, profile), f"branch {profile.branches}, any transit", blocked,
                    " (in the stroke, untimed)")
            if enough():
                break
            continue
        # Rest at the current state, (the ready pose,) and the top of the approach; the approach,
        # stroke and retreat are one piece, so the comb does not stop where it enters and leaves
        # the hair: the spline rounds those corners on their inside, above the hair (it lies in
        # the hull of its control points), and the phase plane slows the comb through them.
        # Stopping there took 1.2 s more a plan (median of the click study's strokes, 25 Dec).
        # Straight to the approach first; through the ready pose if that fails.
        for via in vias():
            attempt = f"branch {profile.branches}, " + ("straight" if via is None else "via ready")
            start = q_current if via is None else via
            if blocked := screen(np.array([start, q[0]])):  # e.g. a straight transit through the head
                refused(StrokePlan(used, ik, None, blocked, profile), attempt, blocked, " (untimed)")
                continue
            tail = piece(q)  # timed once
            tail_samples = len(tail[0])
            lead = [piece(np.array([q_current, q[0]]))] if via is None else [to_ready(via), piece(np.array([via, q[0]]))]
            trajectory = join_pieces(lead + [tail], settings.timing.control_rate_hz)
            with profile.stage("validate"):
                violations = tuple(validate(trajectory.times, trajectory.q, settings.tool, safety, q_current))
            plan = StrokePlan(used, ik, trajectory, violations, profile)
            if plan.ok:
                profile.attempts.append(attempt + ": ok")
                if fastest is None:
                    passed_at = profile.branches
                if fastest is None or trajectory.duration < fastest[0].trajectory.duration:
                    fastest = plan, attempt, origin
                break  # via the ready pose only where the straight transit fails
            # A branch can be reachable and still fail validation, e.g. a transit that leaves the box.
            tail_start = len(trajectory.q) - tail_samples
            in_tail = tuple(v for v in violations if v.kind in _PER_SAMPLE and v.sample >= tail_start)
            # A failure in the stroke is what no transit avoids: report that.
            refused(StrokePlan(used, ik, trajectory, in_tail, profile) if in_tail else plan, attempt, violations,
                    " (in the stroke)" if in_tail else "")
            if in_tail:
                break
        if enough():
            break
    if fastest is not None:
        plan, profile.won, origin = fastest
        if origin != "current":
            ready.remember_win(outward, q_current, plan.ik.q[0])
        return plan
    if best is not None:
        return best
    targets, ik = closest_unreachable(unreachable, profile)  # no branch reaches the whole stroke
    return StrokePlan(CombPoses(targets, comb.stroke, comb.surface_points, comb.filled), ik, None, (), profile)
