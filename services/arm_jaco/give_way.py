"""Give way: on a force trip the comb leaves the hair at once, rather than first stopping on its path.

A comb that stands still in the hair of a head moving into it keeps pressing. A stop ramp (about
0.2 s along the path) followed by a retract planned from rest let the force climb after a 5 N
trip, to 10.5 N and 21.3 N in strokes on the running system with the simulated head swaying.
Giving way instead, each control cycle from the trip on sheds the path's motion and builds motion
out of the hair, as fast as the arm can accelerate (`jm.arm_capability`: 3x the planned accelerations):

    v_goal = DLS(J_p) speed * out                      out: unit, base frame (out_of_hair)
    v_next = v + s (v_goal - v)                         s <= 1: no joint changes speed by more than A_j dt
    v_next = v_next * min(1, min_j vmax_j / |v_next_j|) and no joint moves faster than its limit

J_p is the translational half of the Jacobian: the comb may turn as it leaves, and so the joints'
accelerations move it out faster than holding its orientation would (1.7x at a pose where the
head-shift study tripped; the sway study's worst force after a trip fell from 6.75 to 5.71 N).
It keeps going while the force is above `release_fraction` of the limit and until the comb is
`distance_m` out, so a head that keeps coming is followed, up to `max_distance_m`; then the arm
ramps to rest. A force that does not fall over all that way is not the hair's (a sensor fault):
the driver does not give way again in that run. Each step is checked for the joints' range, the
workspace box and the body keep-out (not the head, skull and face keep-outs, which the comb is
leaving); a step that fails ends giving way where the arm is, with the reason.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from common.jaco import model as jm
from common.jaco.limits import SafetyLimits, pose_violations

_DAMPING = 0.02  # damped least squares: bounded joint speeds near a singular pose


@dataclass(frozen=True, kw_only=True)
class GiveWaySettings:
    """How the comb gives way: metres, m/s; release_fraction is of the run's force limit."""

    distance_m: float = 0.05
    max_distance_m: float = 0.15
    speed_m_s: float = 0.05
    release_fraction: float = 0.3

    def __post_init__(self) -> None:
        if not 0.0 < self.distance_m <= self.max_distance_m:
            raise ValueError("give way: need 0 < distance_m <= max_distance_m")
        if self.speed_m_s <= 0.0 or not 0.0 < self.release_fraction < 1.0:
            raise ValueError("give way: speed_m_s must be positive and release_fraction in (0, 1)")


def out_of_hair(comb_pose: np.ndarray, head_centre: np.ndarray) -> np.ndarray:
    """Unit vector (base frame) out of the hair: back along the comb's teeth (tool -z, which the
    plan points along the hair's inward normal) where that leads away from the head centre,
    otherwise straight away from the centre."""
    pose = np.asarray(comb_pose, dtype=np.float64)
    away = pose[:3, 3] - np.asarray(head_centre, dtype=np.float64)
    away /= max(float(np.linalg.norm(away)), 1e-9)
    back = -pose[:3, 2]
    return back / np.linalg.norm(back) if back @ away > 0 else away


class GiveWay:
    """One give-way, from the cycle of the trip: `step` gives each cycle's joint target."""

    def __init__(self, settings: GiveWaySettings, q: np.ndarray, tool: jm.Tool, limits: SafetyLimits,
                 force_limit_n: float, head_centre: np.ndarray, dt: float) -> None:
        self.settings, self.tool, self.dt = settings, tool, dt
        self.limits = replace(limits, head=None, skull=None, face=None)
        self.release_n = settings.release_fraction * force_limit_n
        start = jm.forward_kinematics(np.asarray(q, dtype=np.float64), tool)
        self.origin, self.direction = start[:3, 3].copy(), out_of_hair(start, head_centre)
        self.done, self.problem = False, ""

    def moved_m(self, q: np.ndarray) -> float:
        """How far out the comb is at q, along the give-way direction (m)."""
        return float((jm.forward_kinematics(q, self.tool)[:3, 3] - self.origin) @ self.direction)

    def step(self, q: np.ndarray, v: np.ndarray, force_n: float) -> np.ndarray | None:
        """The next joint target from the commanded q (6,) moving at v (6,) rad/s, given this
        cycle's force (N); None once it is done (the caller then ramps the arm to rest)."""
        q, v = np.asarray(q, dtype=np.float64), np.asarray(v, dtype=np.float64)
        s, joints = self.settings, self.limits.joints
        moved = self.moved_m(q)
        if moved >= s.distance_m and force_n <= self.release_n:
            self.done = True
            return None
        if moved >= s.max_distance_m:
            self.done, self.problem = True, f"the force stayed over {self.release_n:.1f} N all the way"
            return None
        J, _ = jm.jacobian(q, self.tool)
        Jp = J[:3]
        goal = Jp.T @ np.linalg.solve(Jp @ Jp.T + _DAMPING**2 * np.eye(3), s.speed_m_s * self.direction)
        change = goal - v
        reach = jm.arm_capability(joints).acceleration * self.dt
        v_next = v + change * min(1.0, float(np.min(reach / np.maximum(np.abs(change), 1e-12))))
        v_next *= min(1.0, float(np.min(joints.velocity / np.maximum(np.abs(v_next), 1e-12))))
        q_next = q + v_next * self.dt
        problems = pose_violations(q_next[None], self.tool, self.limits)
        if problems:
            self.done, self.problem = True, f"the comb could not give way further ({problems[0]})"
            return None
        return q_next
