"""Inverse kinematics along a comb path: damped least squares on the numpy JACO model.

`solve_path` takes the whole sequence of tool poses (approach, stroke, retreat) and returns one
joint solution per pose plus a reachability report, never a silently shortened path:

1. The first pose is solved from the given seed (the arm's current state), which picks the arm's
   configuration branch for the whole stroke.
2. All other poses are solved together, as one batch, starting from that first solution: numpy's
   per-call overhead dominates at this size (the Jacobian of 1 pose took ~0.1 ms, of 100 poses
   ~0.3 ms, on the project's 2-core machine), and bounded steps from a common seed keep every
   solution on the same branch.
3. Walking the path in order, any pose whose batch solution did not converge or jumps too far from
   its predecessor's is solved again, warm-started from the predecessor's solution when that one
   was reached.
4. Continuous joints are unwrapped to lie within pi of their predecessor; a remaining joint step
   larger than `max_joint_jump_rad` from a reached neighbour is reported as a flip.

A planner trying many branches stops each at its first failed pose (`until_failure`); `finish_path`
walks the one it reports on to the end, reusing steps 1 and 2. `solve_paths` solves many paths
(branches) as one problem: their steps share batches, for numpy's per-call overhead.

Errors: position in metres (tool origin), orientation as the angle (rad) of R_target R^T.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from enum import Enum

import numpy as np

from common.jaco import model as jm


@dataclass(frozen=True, kw_only=True)
class IKSettings:
    """Tolerances and step control of the damped-least-squares solver."""

    position_tolerance_m: float = 1e-3  # a pose counts as reached within these
    orientation_tolerance_rad: float = float(np.radians(1.0))
    # ...but the solver iterates on to these: residuals of up to the acceptance tolerance differ
    # from pose to pose and would make the joint path jitter (near the wrist singularity joints 4
    # and 6 amplify them), while converging further costs only an iteration or two.
    converged_position_m: float = 1e-5
    converged_orientation_rad: float = 1e-4
    max_iterations: int = 80
    # Levenberg-Marquardt style damping lambda^2 = min_damping + error_damping * |e|^2 (m^2):
    # heavy while far from the target (stable steps past singularities), ~none close to it (fast,
    # exact convergence even near the wrist singularity, where joint 5 is near 0).
    min_damping: float = 1e-6
    error_damping: float = 1.0
    orientation_weight_m_per_rad: float = 0.1  # 1 deg of orientation error weighs like 1.7 mm
    max_step_rad: float = 0.15  # largest change of any joint in one iteration
    # A pose whose weighted error shrank by less than this fraction over the last `stall_window`
    # iterations stops: it sits at the edge of the workspace or a joint limit, and iterating it to
    # max_iterations took ~90 % of the planning time of an unreachable stroke. A window of 5
    # rather than 10 iterations: 32 % fewer iterations over the plan profile's 60 plans, the same
    # 29 offered with the same durations but one (32.0 -> 34.0 s).
    stall_fraction: float = 0.1
    stall_window: int = 5
    max_joint_jump_rad: float = 0.35  # largest change of any joint between neighbouring poses


class IKFailure(str, Enum):
    """Why a pose was not reached."""

    POSITION = "position_error"  # the tool origin stayed farther than the tolerance from the target
    ORIENTATION = "orientation_error"  # the position converged but the orientation did not
    JOINT_LIMIT = "joint_limit"  # not converged with joint 2 or 3 pressed against its limit
    JOINT_JUMP = "joint_jump"  # reached, but a joint moves too far from the previous pose's solution


@dataclass(frozen=True)
class PoseReport:
    index: int
    position_error_m: float
    orientation_error_rad: float
    failure: IKFailure | None  # None: reached


@dataclass(frozen=True)
class PathIK:
    """Joint solutions q (N, 6) in rad, SDK convention, and one report per pose (up to the first
    failure only, when solved `until_failure`; `finish_path` then walks it to the end)."""

    q: np.ndarray
    reports: tuple[PoseReport, ...]
    problem: _PathSolve | None = field(default=None, repr=False, compare=False)  # what finish_path resumes from

    @property
    def reachable(self) -> bool:
        return all(r.failure is None for r in self.reports)

    @property
    def failures(self) -> tuple[PoseReport, ...]:
        return tuple(r for r in self.reports if r.failure is not None)


@dataclass(frozen=True)
class _PathSolve:
    """A path's IK problem and, once solved, steps 1 and 2 (every pose solved from the first
    pose's solution) as (q, pos_err, rot_err, at_limit): kept so that a path stopped at its first
    failure can be walked to the end without solving them again."""

    targets: np.ndarray
    first: tuple[np.ndarray, ...]
    tool: jm.Tool | None
    limits: jm.JointLimits
    settings: IKSettings
    batch: tuple[np.ndarray, ...] | None = None


def _shared(problems: list[_PathSolve]) -> _PathSolve:
    """The first of problems that share one tool, limits and settings (one batch can hold only those)."""
    head = problems[0]
    assert all(p.tool is head.tool and p.limits is head.limits and p.settings is head.settings for p in problems), \
        "problems solved together share one tool, limits and settings"
    return head


def _solve_together(problems: list[_PathSolve]) -> list[_PathSolve]:
    """Step 2 of each problem in one batch (their paths may differ; tool, limits and settings are
    the first's): every pose solved from its problem's first pose's solution."""
    head = _shared(problems)
    targets = np.concatenate([p.targets for p in problems])
    starts = np.concatenate([np.repeat(p.first[0], len(p.targets), axis=0) for p in problems])
    solved = solve_batch(targets, starts, head.tool, head.limits, head.settings)
    out, at = [], 0
    for problem in problems:
        n = len(problem.targets)
        batch = tuple(a[at : at + n].copy() for a in solved)
        at += n
        for mine, first in zip(batch, problem.first):
            mine[0] = first[0]  # step 1's own answer for the first pose
        out.append(replace(problem, batch=batch))
    return out


def _stopped_at_first(problem: _PathSolve) -> PathIK | None:
    """The report of a path whose very first pose fails (so `until_failure` ends there), else None."""
    first, n = problem.first, len(problem.targets)
    failure = _failure(first[1][0], first[2][0], first[3][0], problem.settings)
    if failure is None or n == 1:
        return None
    return PathIK(np.repeat(first[0], n, axis=0), (PoseReport(0, float(first[1][0]), float(first[2][0]), failure),), problem)


def _pose_errors(targets: np.ndarray, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) position and (N, 3) rotation-vector errors, target minus current."""
    return targets[:, :3, 3] - poses[:, :3, 3], jm.rotation_error(targets[:, :3, :3], poses[:, :3, :3])


def solve_batch(
    targets: np.ndarray,
    seeds: np.ndarray,
    tool: jm.Tool | None,
    limits: jm.JointLimits,
    settings: IKSettings,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Solve N independent poses (N, 4, 4) from seeds (N, 6).

    Returns q (N, 6), position errors (N,) in m, orientation errors (N,) in rad, and (N,) bool:
    a bounded joint sits at its limit. Converged and stalled poses stop moving; the rest iterate on.
    """
    q = np.array(seeds, dtype=np.float64)
    weight = np.array([1.0, 1.0, 1.0] + [settings.orientation_weight_m_per_rad] * 3)
    lower = np.where(limits.bounded, limits.lower, -np.inf)
    upper = np.where(limits.bounded, limits.upper, np.inf)
    q = np.clip(q, lower, upper)
    active = np.arange(len(q))
    pos_err = np.full(len(q), np.inf)
    rot_err = np.full(len(q), np.inf)
    checkpoint = np.full(len(q), np.inf)  # weighted error `stall_window` iterations ago
    eye = np.eye(6)
    # The active poses' own arrays (q_a, goal) are kept compact and shrunk only when some finish:
    # at the sizes IK sees, numpy's per-call overhead, not arithmetic, is most of an iteration.
    q_a, goal = q.copy(), targets
    for iteration in range(settings.max_iterations + 1):
        J, poses = jm.jacobian(q_a, tool)
        dp, dr = _pose_errors(goal, poses)
        pe, re = np.sqrt(np.einsum("ij,ij->i", dp, dp)), np.sqrt(np.einsum("ij,ij->i", dr, dr))
        pos_err[active], rot_err[active] = pe, re
        done = (pe < settings.converged_position_m) & (re < settings.converged_orientation_rad)
        if iteration % settings.stall_window == 0:
            now = np.hypot(pe, settings.orientation_weight_m_per_rad * re)
            done |= now > (1.0 - settings.stall_fraction) * checkpoint[active]
            checkpoint[active] = now
        if done.any():
            q[active] = q_a
            keep = ~done
            active, q_a, goal, J, dp, dr = active[keep], q_a[keep], goal[keep], J[keep], dp[keep], dr[keep]
            if active.size == 0:
                break
        Jw = J * weight[None, :, None]
        error = (np.concatenate([dp, dr], axis=1) * weight)[..., None]
        # dq = J^T (J J^T + lambda^2 I)^-1 e: well behaved near singularities (the wrist aligned).
        damping = settings.min_damping + settings.error_damping * np.sum(error**2, axis=(1, 2))
        gram = Jw @ np.swapaxes(Jw, 1, 2) + damping[:, None, None] * eye
        dq = (np.swapaxes(Jw, 1, 2) @ np.linalg.solve(gram, error))[..., 0]
        biggest = np.max(np.abs(dq), axis=1, keepdims=True)
        dq *= np.minimum(1.0, settings.max_step_rad / np.maximum(biggest, 1e-12))
        q_a = np.minimum(np.maximum(q_a + dq, lower), upper)
    else:
        q[active] = q_a
    at_limit = np.any(limits.bounded & ((q <= lower + 1e-9) | (q >= upper - 1e-9)), axis=1)
    return q, pos_err, rot_err, at_limit


def _failure(pos_err: float, rot_err: float, at_limit: bool, settings: IKSettings) -> IKFailure | None:
    if pos_err < settings.position_tolerance_m and rot_err < settings.orientation_tolerance_rad:
        return None
    if at_limit:
        return IKFailure.JOINT_LIMIT
    if pos_err >= settings.position_tolerance_m:
        return IKFailure.POSITION
    return IKFailure.ORIENTATION


def _unwrap_to(q: np.ndarray, reference: np.ndarray, continuous: np.ndarray) -> np.ndarray:
    """Shift continuous joints of q by whole turns to lie within pi of `reference`."""
    turns = np.round((q - reference) / (2 * np.pi))
    return np.where(continuous, q - turns * 2 * np.pi, q)


def solve_path(
    targets: np.ndarray,
    q_seed: np.ndarray,
    tool: jm.Tool | None = None,
    limits: jm.JointLimits | None = None,
    settings: IKSettings | None = None,
    until_failure: bool = False,
) -> PathIK:
    """Joint solutions for tool poses `targets` (N, 4, 4) along a path, from q_seed (6,) in rad.

    `until_failure`: stop at the first pose that fails, which settles that the path is unreachable
    (the reports then end there; a planner trying many branches needs no more, and most of the
    time of an unreachable branch went into poses after that one; `finish_path` walks on).
    """
    return solve_paths(targets, np.asarray(q_seed, dtype=np.float64)[None], tool, limits, settings, until_failure)[0]


def solve_paths(
    targets: np.ndarray | Sequence[np.ndarray],
    seeds: np.ndarray,
    tool: jm.Tool | None = None,
    limits: jm.JointLimits | None = None,
    settings: IKSettings | None = None,
    until_failure: bool = True,
) -> list[PathIK]:
    """`solve_path(path, seed, ...)` for each of seeds (K, 6), with all K problems solved as one:
    each step's poses in one batch, the walks in step (`_walk_all`). `targets`: one (N, 4, 4) path
    for every seed, or K paths, one per seed (any lengths). Each pose iterates on its own, so
    stacking them changes only rounding (joint angles agree within 1e-10 rad) and numpy's per-call
    overhead, which is most of the time of short batches: 8 seeds on one stroke took 4-29 ms
    instead of 24-59 ms."""
    limits = limits or jm.JointLimits()
    settings = settings or IKSettings()
    seeds = np.asarray(seeds, dtype=np.float64).reshape(-1, jm.N_JOINTS)
    paths = [np.asarray(targets, dtype=np.float64)] * len(seeds) if isinstance(targets, np.ndarray) and targets.ndim == 3 \
        else [np.asarray(t, dtype=np.float64) for t in targets]
    assert len(paths) == len(seeds), "one path per seed"
    firsts = solve_batch(np.stack([path[0] for path in paths]), seeds, tool, limits, settings)
    problems = [_PathSolve(path, tuple(a[k : k + 1] for a in firsts), tool, limits, settings) for k, path in enumerate(paths)]
    out = {k: stopped for k, problem in enumerate(problems)
           if until_failure and (stopped := _stopped_at_first(problem)) is not None}
    pending = [k for k in range(len(problems)) if k not in out]
    if pending:
        out.update(zip(pending, _walk_all(_solve_together([problems[k] for k in pending]), until_failure)))
    return [out[k] for k in range(len(problems))]


def finish_path(result: PathIK) -> PathIK:
    """A path that solve_path stopped at its first failure (`until_failure`), walked to its end,
    as solve_path without until_failure would have solved it, but without solving its batch again;
    a complete path as it is."""
    return finish_paths([result])[0]


def finish_paths(results: list[PathIK]) -> list[PathIK]:
    """`finish_path` of each, all at once: the batches not yet solved (paths stopped at their first
    pose) in one batch, then the walks in step; one such group per tool, limits and settings."""
    groups: dict[tuple[int, int, int], list[int]] = {}
    for k, r in enumerate(results):
        if r.problem is not None:
            groups.setdefault((id(r.problem.tool), id(r.problem.limits), id(r.problem.settings)), []).append(k)
    finished = {}
    for pending in groups.values():
        problems = {k: results[k].problem for k in pending}
        unsolved = [k for k in pending if problems[k].batch is None]
        if unsolved:
            problems.update(zip(unsolved, _solve_together([problems[k] for k in unsolved])))
        finished.update(zip(pending, _walk_all([problems[k] for k in pending], until_failure=False)))
    return [finished.get(k, r) for k, r in enumerate(results)]


def _walk_all(problems: list[_PathSolve], until_failure: bool) -> list[PathIK]:
    """solve_path's steps 3 and 4 for each solved problem (on copies of their batches), walked in
    step: at each pose index the poses to solve again, one per path, go in one batch."""
    head = _shared(problems)
    settings, continuous = head.settings, ~head.limits.bounded
    arrays = [tuple(a.copy() for a in p.batch) for p in problems]
    reports = [[PoseReport(0, float(pe[0]), float(re[0]), _failure(pe[0], re[0], al[0], settings))] for _, pe, re, al in arrays]
    for i in range(1, max(len(p.targets) for p in problems)):
        live = [k for k, p in enumerate(problems) if i < len(p.targets) and not (until_failure and reports[k][-1].failure is not None)]
        if not live:
            break
        verdicts, again = {}, []
        for k in live:
            q, pos_err, rot_err, at_limit = arrays[k]
            q[i] = _unwrap_to(q[i], q[i - 1], continuous)
            failure = _failure(pos_err[i], rot_err[i], at_limit[i], settings)
            jumps = np.max(np.abs(q[i] - q[i - 1])) > settings.max_joint_jump_rad
            # Re-solve from the predecessor only where that is a good warm start (it was reached);
            # inside an unreachable stretch a retry per pose would cost ~10 ms each and fail anyway.
            if reports[k][-1].failure is None and (failure is not None or jumps):
                again.append(k)
            verdicts[k] = failure, jumps
        if again:
            one = solve_batch(np.stack([problems[k].targets[i] for k in again]), np.stack([arrays[k][0][i - 1] for k in again]),
                              head.tool, head.limits, settings)
            for j, k in enumerate(again):
                q, pos_err, rot_err, at_limit = arrays[k]
                q[i], pos_err[i], rot_err[i], at_limit[i] = _unwrap_to(one[0][j], q[i - 1], continuous), one[1][j], one[2][j], one[3][j]
                verdicts[k] = (_failure(pos_err[i], rot_err[i], at_limit[i], settings),
                               np.max(np.abs(q[i] - q[i - 1])) > settings.max_joint_jump_rad)
        for k in live:
            failure, jumps = verdicts[k]
            # After an unreachable stretch there is no reached neighbour to flip away from.
            if failure is None and reports[k][-1].failure is None and jumps:
                failure = IKFailure.JOINT_JUMP
            _, pos_err, rot_err, _ = arrays[k]
            reports[k].append(PoseReport(i, float(pos_err[i]), float(rot_err[i]), failure))
    return [PathIK(arrays[k][0], tuple(reports[k]), p if until_failure and len(reports[k]) < len(p.targets) else None)
            for k, p in enumerate(problems)]
