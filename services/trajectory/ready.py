"""The "ready" configuration of one side of the head: where the arm waits to comb that side.

Strokes seen from one camera view share a hair plane, so their comb poses all face the same way
(teeth along -normal). The ready pose holds the comb `standoff_m` outside the head's keep-out
sphere on that side, straight out from the head centre along the plane's normal, teeth toward the
head and sweeping down (back, on top of the head). Its arm configuration is the best-conditioned
IK solution whose joint-space move from the arm's current state passes the validator.

The planner uses it twice (stroke_plan.py): as the first IK seed after the current state, so
that the stroke starts on an arm configuration that suits the side rather than whatever damped
least squares reaches from far away; and as a via point when the straight joint move from the
current state to the approach would leave the workspace box or cross the head: current -> ready
-> approach, at rest at ready. Both legs are validated like every trajectory.
"""

from __future__ import annotations

import numpy as np

from services.trajectory import jaco_model as jm
from services.trajectory.comb_poses import turned_half
from services.trajectory.inverse_kinematics import IKSettings, solve_batch
from services.trajectory.limits import HeadKeepOut, SafetyLimits, validate
from services.trajectory.timing import TimingSettings, time_trajectory

_DOWN = np.array([0.0, 0.0, -1.0])
_BACK = np.array([-1.0, 0.0, 0.0])  # the person faces +x


def ready_pose(head: HeadKeepOut, outward: np.ndarray, standoff_m: float) -> np.ndarray:
    """Comb pose (4, 4): `standoff_m` outside the keep-out sphere along unit-ish `outward`, teeth in."""
    n = np.asarray(outward, dtype=np.float64) / np.linalg.norm(outward)
    sweep = _DOWN - (_DOWN @ n) * n
    if np.linalg.norm(sweep) < 0.3:  # looking down at the top of the head: sweep toward the back
        sweep = _BACK - (_BACK @ n) * n
    y = sweep / np.linalg.norm(sweep)
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2] = np.cross(y, -n), y, -n
    pose[:3, 3] = head.centre + (head.radius_m + standoff_m) * n
    return pose


def ready_configuration(
    outward: np.ndarray,
    q_current: np.ndarray,
    safety: SafetyLimits,
    seeds: np.ndarray,
    tool: jm.Tool,
    ik: IKSettings,
    timing: TimingSettings,
    standoffs_m: tuple[float, ...] = (0.12, 0.06),
    candidates: int = 4,
) -> np.ndarray | None:
    """Joint angles (6,) of the ready pose for hair facing `outward` (base frame), or None.

    For each standoff in turn (the front of the head is out of reach 12 cm out), solves the ready
    pose and its half-turned twin from every seed (N, 6); tries the `candidates` best-conditioned
    distinct solutions, nearest the current state first among equals, and returns the first whose
    rest-to-rest joint move from q_current passes `safety`. None when `safety` has no head or no
    candidate passes.
    """
    if safety.head is None:
        return None
    for standoff in standoffs_m:
        q = _ready_at(ready_pose(safety.head, outward, standoff), q_current, safety, seeds, tool, ik, timing, candidates)
        if q is not None:
            return q
    return None


def _ready_at(
    pose: np.ndarray, q_current: np.ndarray, safety: SafetyLimits, seeds: np.ndarray, tool: jm.Tool, ik: IKSettings,
    timing: TimingSettings, candidates: int,
) -> np.ndarray | None:
    targets = np.concatenate([np.repeat(pose[None], len(seeds), 0), np.repeat(turned_half(pose)[None], len(seeds), 0)])
    q, pos_err, rot_err, _ = solve_batch(targets, np.vstack([seeds, seeds]), tool, safety.joints, ik)
    q = q[(pos_err < ik.position_tolerance_m) & (rot_err < ik.orientation_tolerance_rad)]
    continuous = ~safety.joints.bounded
    q = np.where(continuous, q - np.round((q - q_current) / (2 * np.pi)) * 2 * np.pi, q)
    J, _ = jm.jacobian(q, tool)
    conditioning = np.linalg.svd(J, compute_uv=False)[:, -1]
    # Conditioning in steps of 0.02 first (well away from singularities), then the shortest move.
    order = np.lexsort((np.max(np.abs(q - q_current), axis=1), -np.round(conditioning / 0.02)))
    tried: list[np.ndarray] = []
    for candidate in q[order]:
        if len(tried) == candidates:
            break
        if any(np.max(np.abs(candidate - other)) < 0.2 for other in tried):
            continue
        tried.append(candidate)
        move = time_trajectory([np.array([q_current, candidate])], tool, safety.joints, timing)
        if not validate(move.times, move.q, tool, safety, q_current):
            return candidate
    return None
