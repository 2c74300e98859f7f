"""From a pixel path to a validated, timed JACO trajectory: the trajectory service's pure pipeline.

pixel path + depth + hair plane -> comb poses (`comb_poses`) -> IK along them with a choice of
arm configuration (below) -> timing (`timing`) -> validation (`limits`). Nothing here talks to
the bus; the service (main.py) feeds it and publishes what it returns.

Choosing the arm configuration ("branch"): a 6-joint arm reaches most poses in several ways
(elbow, wrist), and the comb is symmetric about its teeth, so each stroke can also be combed with
the frame turned by pi (`comb_poses.turned_half`). IK seeded from the arm's current state picks
the branch nearest to it; it is kept if the whole path is reachable and the Jacobian's smallest
singular value stays above `min_singular_value` along it (away from the wrist singularity, where
joints 4 and 6 would have to spin and the stroke would crawl). Otherwise the ready configuration
of this side of the head (`ready.py`) seeds the IK, then a fixed set of seeds spread over the
joint ranges (continuous joints unwrapped toward the current state), and then the reachable but
poorly conditioned branches, best conditioned first. Each reachable branch is timed and
validated in turn, first with a straight joint move from the current state to the approach, then
(if that leaves the workspace box or crosses the head) through the ready configuration; the
first that passes is the plan. The ready configuration is computed only when needed (~0.1-0.3 s).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from functools import cache

import numpy as np

from services.trajectory import jaco_model as jm
from services.trajectory.comb_poses import CombPoses, StrokeGeometry, comb_poses, turned_half
from services.trajectory.hair_plane import HairPlane
from services.trajectory.inverse_kinematics import IKSettings, PathIK, solve_batch, solve_path
from services.trajectory.limits import SafetyLimits, Violation, validate
from services.trajectory.ready import ready_configuration
from services.trajectory.timing import TimedTrajectory, TimingSettings, time_trajectory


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


@dataclass(frozen=True)
class StrokePlan:
    """What the planner made of one request. `ok` only when the trajectory may be offered."""

    comb: CombPoses  # the targets actually used (turned by pi if that branch won)
    ik: PathIK
    trajectory: TimedTrajectory | None
    violations: tuple[Violation, ...]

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
) -> Iterator[tuple[np.ndarray, PathIK]]:
    """Candidate (targets, IK) pairs, best first; see the module docstring.

    Yields reachable, well-conditioned branches from the current state, then from the seeds that
    `preferred()` returns (called only once the current state's branches are used up: the ready
    configuration costs ~0.1-0.3 s), then from the fallback seeds (nearest first), then the
    remaining reachable ones by conditioning, and finally, if nothing was reachable, the attempt
    with the fewest failures (for its report).
    """
    frames = (poses, turned_half(poses))
    weak: list[tuple[float, np.ndarray, PathIK]] = []
    unreachable: list[tuple[int, np.ndarray, PathIK]] = []

    def sort(targets: np.ndarray, result: PathIK) -> bool:
        """True if the branch is good enough to offer now; otherwise keep it for later."""
        if not result.reachable:
            unreachable.append((len(result.failures), targets, result))
            return False
        conditioning = _conditioning(result.q, settings.tool)
        if conditioning >= settings.min_singular_value:
            return True
        weak.append((conditioning, targets, result))
        return False

    for targets in frames:
        result = solve_path(targets, q_current, settings.tool, settings.joints, settings.ik)
        if sort(targets, result):
            yield targets, result
    for start in preferred():
        for targets in frames:
            result = solve_path(targets, start, settings.tool, settings.joints, settings.ik)
            if sort(targets, result):
                yield targets, result
    seeds = fallback_seeds(settings.fallback_seeds, settings.joints)
    continuous = ~settings.joints.bounded
    for targets in frames:
        first = np.repeat(targets[:1], len(seeds), axis=0)
        q, pos_err, rot_err, _ = solve_batch(first, seeds, settings.tool, settings.joints, settings.ik)
        starts = q[(pos_err < settings.ik.position_tolerance_m) & (rot_err < settings.ik.orientation_tolerance_rad)]
        # Unwrap continuous joints toward the current state, then try the nearest distinct ones.
        starts = np.where(continuous, starts - np.round((starts - q_current) / (2 * np.pi)) * 2 * np.pi, starts)
        starts = starts[np.argsort(np.max(np.abs(starts - q_current), axis=1))]
        distinct: list[np.ndarray] = []
        for start in starts:
            if len(distinct) == settings.max_branches:
                break
            if all(np.max(np.abs(start - other)) > 0.2 for other in distinct):
                distinct.append(start)
                result = solve_path(targets, start, settings.tool, settings.joints, settings.ik)
                if sort(targets, result):
                    yield targets, result
    for _, targets, result in sorted(weak, key=lambda item: -item[0]):
        yield targets, result
    if unreachable:
        _, targets, result = min(unreachable, key=lambda item: item[0])
        yield targets, result


def plan_stroke(
    pixels: np.ndarray,
    depth_mm: np.ndarray,
    K: np.ndarray,
    T_base_cam: np.ndarray,
    plane: HairPlane,
    q_current: np.ndarray,
    safety: SafetyLimits,
    settings: PlannerSettings | None = None,
) -> StrokePlan:
    """Plan one stroke along `pixels` (N, 2) from the arm's current joint angles q_current (6,).

    Raises `depth_lookup.MissingDepthError` when path pixels have no depth nearby. Otherwise
    always returns a plan: `ok`, or with the IK report / violations that say why not.
    """
    settings = settings or PlannerSettings()
    comb = comb_poses(pixels, depth_mm, K, T_base_cam, plane, settings.geometry)
    return plan_poses(comb, q_current, safety, settings)


def plan_poses(comb: CombPoses, q_current: np.ndarray, safety: SafetyLimits, settings: PlannerSettings | None = None) -> StrokePlan:
    """Plan the comb poses of one stroke (approach, stroke, retreat) from joint angles q_current (6,)."""
    settings = settings or PlannerSettings()
    q_current = np.asarray(q_current, dtype=np.float64)

    @cache
    def ready() -> tuple[np.ndarray, ...]:
        """The ready configuration of this side of the head (ready.py), or nothing; on first use."""
        seeds = np.vstack([q_current, fallback_seeds(settings.fallback_seeds, settings.joints)])
        found = ready_configuration(-comb.poses[0, :3, 2], q_current, safety, seeds, settings.tool, settings.ik, settings.timing)
        return () if found is None else (found,)

    def vias() -> Iterator[np.ndarray | None]:
        yield None  # straight from the current state to the approach
        yield from ready()

    best: StrokePlan | None = None
    for targets, ik in branches(comb.poses, q_current, settings, ready):
        used = CombPoses(targets, comb.stroke, comb.surface_points, comb.filled)
        if not ik.reachable:  # only offered once no reachable branch is left
            return best or StrokePlan(used, ik, None, ())
        q, stroke = ik.q, comb.stroke
        # Rest at every corner: the current state, (the ready pose,) the top of the approach, both
        # ends of the stroke. Straight to the approach first; through the ready pose if that fails.
        for via in vias():
            lead = [np.array([q_current, q[0]])] if via is None else [np.array([q_current, via]), np.array([via, q[0]])]
            pieces = lead + [q[: stroke.start + 1], q[stroke], q[stroke.stop - 1 :]]
            trajectory = time_trajectory(pieces, settings.tool, settings.joints, settings.timing)
            plan = StrokePlan(used, ik, trajectory, tuple(validate(trajectory.times, trajectory.q, settings.tool, safety, q_current)))
            if plan.ok:
                return plan
            # A branch can be reachable and still fail validation, e.g. a transit that leaves the box.
            if best is None or len(plan.violations) < len(best.violations):
                best = plan
    assert best is not None, "branches() always yields at least one candidate"
    return best
