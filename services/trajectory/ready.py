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

import pickle
from dataclasses import replace

import numpy as np

from common.jaco import model as jm
from common.jaco.inverse_kinematics import IKSettings, solve_batch
from common.jaco.limits import HeadKeepOut, SafetyLimits, validate
from common.jaco.timing import TimingSettings, time_piece, time_trajectory
from services.trajectory.comb_poses import turned_half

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


def _about_the_head(safety: SafetyLimits) -> tuple[SafetyLimits, np.ndarray]:
    """The limits with the person's keep-outs taken relative to the head sphere's centre (rounded
    to a nanometre, so that limits built around two centres compare equal), and that centre. The
    workspace box stays where the arm was set up ([safety]), so it is compared as it is."""
    if safety.head is None:
        return safety, np.zeros(3)
    c = safety.head.centre

    def rel(p: np.ndarray) -> np.ndarray:
        return np.round(np.asarray(p) - c, 9)

    about = replace(safety, head=replace(safety.head, centre=rel(c)),
                    body=None if safety.body is None else replace(safety.body, top=rel(safety.body.top)),
                    skull=None if safety.skull is None else replace(safety.skull, centre=rel(safety.skull.centre)),
                    face=None if safety.face is None else replace(safety.face, centre=rel(safety.face.centre)),
                    speed_zone=None if safety.speed_zone is None else replace(safety.speed_zone, centre=rel(safety.speed_zone.centre)))
    return about, c.copy()


class ReadyCache:
    """Ready configurations already found, reused across clicks (finding one costs ~0.1-0.3 s).

    A ready configuration depends on the limits, tool, IK and timing settings and the seeds (the key,
    exact), on the arm's current joints and on the hair plane's normal. Clicks on one view share
    both: the arm rests between them and the segmenter fits the plane of the same hair on every
    frame, with a little noise (the simulated person's sway turns it by up to ~2.3 degrees). So an
    entry is reused for joints within `max_joint_rad` and a normal within `max_angle_rad` of its
    own: the ready pose is only an IK seed and a via point; the move to it was validated from
    (nearly) these joints, and every trajectory through it is validated again in full from the
    exact current state. "None found" is remembered too. For the same reason an entry is reused
    for a head (the keep-outs' centre) within `max_head_m` of its own: with `[safety] follow_head`
    the head moves with every sway, and the search would otherwise run again each time.

    It also remembers the first pose of each branch that won a plan on a side (`remember_win`), for
    the next click's IK there (`wins`), matched the same way.
    """

    def __init__(self, max_angle_rad: float = float(np.radians(3.0)), max_joint_rad: float = 1e-3, size: int = 16,
                 max_head_m: float = 0.02):
        self.max_angle_rad, self.max_joint_rad, self.size, self.max_head_m = max_angle_rad, max_joint_rad, size, max_head_m
        # key, head centre, q, outward, answer
        self._entries: list[tuple[bytes, np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]] = []
        self.computed = 0  # how many lookups had to search (the rest were answered from the cache)
        self._moves: dict[bytes, tuple[np.ndarray, ...]] = {}
        self._wins: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # q_current, outward, first pose's joints

    def _near(self, q: np.ndarray, normal: np.ndarray, q_current: np.ndarray, n: np.ndarray) -> bool:
        return bool(np.max(np.abs(q - q_current)) <= self.max_joint_rad and normal @ n >= np.cos(self.max_angle_rad))

    def configuration(
        self, outward: np.ndarray, q_current: np.ndarray, safety: SafetyLimits, seeds: np.ndarray, tool: jm.Tool,
        ik: IKSettings, timing: TimingSettings,
    ) -> np.ndarray | None:
        """`ready_configuration` seeded from q_current, then `seeds` (N, 6); cached as above."""
        q_current = np.asarray(q_current, dtype=np.float64)
        n = np.asarray(outward, dtype=np.float64) / np.linalg.norm(outward)
        about, head = _about_the_head(safety)
        zone = timing.speed_zone  # timed within the limits' speed zone, around the same centre
        timing_about = timing if zone is None else replace(timing, speed_zone=replace(zone, centre=np.round(zone.centre - head, 9)))
        key = pickle.dumps((about, np.asarray(seeds, dtype=np.float64), tool, ik, timing_about))
        for i, (k, centre, q, normal, answer) in enumerate(self._entries):
            if k == key and np.linalg.norm(centre - head) <= self.max_head_m and self._near(q, normal, q_current, n):
                self._entries.append(self._entries.pop(i))  # most recently used last
                return answer
        answer = ready_configuration(outward, q_current, safety, np.vstack([q_current, seeds]), tool, ik, timing)
        self.computed += 1
        self._entries = (self._entries + [(key, head, q_current.copy(), n, answer)])[-self.size :]
        return answer

    def remember_win(self, outward: np.ndarray, q_current: np.ndarray, q_first: np.ndarray) -> None:
        """A plan on this side from (nearly) these joints won on a branch the current state's IK did
        not reach, its first pose at q_first: the next click's IK tries it before the ready
        configuration and the fallback seeds (nearby strokes on one side share a branch)."""
        n = np.asarray(outward, dtype=np.float64) / np.linalg.norm(outward)
        self._wins = [w for w in self._wins if np.max(np.abs(w[2] - q_first)) > 0.2] + [(np.array(q_current, float), n, np.array(q_first, float))]
        self._wins = self._wins[-self.size :]

    def wins(self, outward: np.ndarray, q_current: np.ndarray, most: int = 2) -> tuple[np.ndarray, ...]:
        """Up to `most` remembered first-pose joints for this side and these joints, newest first."""
        n = np.asarray(outward, dtype=np.float64) / np.linalg.norm(outward)
        near = [q_first for q, normal, q_first in reversed(self._wins) if self._near(q, normal, np.asarray(q_current, float), n)]
        return tuple(near[:most])

    def move(self, q_current: np.ndarray, ready: np.ndarray, tool: jm.Tool, joints: jm.JointLimits,
             timing: TimingSettings) -> tuple[np.ndarray, ...]:
        """`timing.time_piece` of the straight move from q_current to a ready configuration: the
        same for every click until the arm moves, so it is timed once (exact key)."""
        waypoints = np.array([q_current, ready], dtype=np.float64)
        key = waypoints.tobytes() + pickle.dumps((tool, joints, timing))
        if key not in self._moves:
            if len(self._moves) >= self.size:
                self._moves.pop(next(iter(self._moves)))
            self._moves[key] = time_piece(waypoints, tool, joints, timing)
        return self._moves[key]
