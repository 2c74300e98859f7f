"""The driver's own check of an accepted trajectory, with the reasons in plain words.

The planner validated the trajectory already; the driver checks again with the same validator
(`common.jaco.limits.validate`) against the arm's *current* measured joints, because it
trusts no sender: joint ranges, velocity, acceleration and jerk by finite differences of the
samples it would play, comb speed, the workspace box, the head keep-out sphere, the torso
keep-out (shoulders and chest), the keep-out for the comb's teeth (skull and neck) and the face's of [safety], the maximum duration,
uniform sampling at the driver's control rate, and a first sample close to where the arm is now.
"""

from __future__ import annotations

import numpy as np

from common.jaco import model as jm
from common.jaco.limits import SafetyLimits, Violation, ViolationKind, validate
from common.messages import TrajectoryPreview


def describe(v: Violation, dt: float) -> str:
    """One violation as a sentence a caregiver can read."""
    joint = f"joint {v.joint + 1}" if v.joint is not None else ""
    at = f"at {v.sample * dt:.2f} s"
    kind = v.kind
    if kind is ViolationKind.SAMPLING:
        return f"the samples are not spaced {dt:.3f} s apart, as the arm plays them"
    if kind is ViolationKind.JOINT_RANGE:
        return f"{joint} would reach {np.degrees(v.value):.1f} deg {at}, past its limit of {np.degrees(v.limit):.1f} deg"
    if kind in (ViolationKind.VELOCITY, ViolationKind.ACCELERATION, ViolationKind.JERK):
        unit = {ViolationKind.VELOCITY: "rad/s", ViolationKind.ACCELERATION: "rad/s^2", ViolationKind.JERK: "rad/s^3"}[kind]
        return f"{joint} {kind.value} {v.value:.3g} {unit} {at} is over its limit of {v.limit:.3g} {unit}"
    if kind is ViolationKind.COMB_SPEED:
        return f"the comb would move at {v.value:.3f} m/s {at}, over the {v.limit:.3f} m/s limit"
    if kind is ViolationKind.WORKSPACE:
        return f"the comb would leave the workspace box around the head by {v.value * 100:.1f} cm {at}"
    if kind is ViolationKind.HEAD_KEEP_OUT:
        return f"the arm would enter the head's keep-out sphere by {v.value * 100:.1f} cm {at}"
    if kind is ViolationKind.SKULL_KEEP_OUT:
        return f"the comb's teeth would go {v.value * 1000:.0f} mm into the head or neck {at} (at most {v.limit * 1000:.0f} mm)"
    if kind is ViolationKind.FACE_KEEP_OUT:
        return f"the comb would go {v.value * 1000:.0f} mm over the person's face {at}"
    if kind is ViolationKind.BODY_KEEP_OUT:
        return f"the arm would pass {v.value * 100:.1f} cm into the person's shoulders or chest {at}"
    if kind is ViolationKind.DURATION:
        return f"it lasts {v.value:.1f} s, longer than the {v.limit:.0f} s allowed"
    return f"it starts {np.degrees(v.value):.2f} deg away from where {joint} is now (at most {np.degrees(v.limit):.2f} deg)"


def check_trajectory(preview: TrajectoryPreview, q_now: np.ndarray, limits: SafetyLimits, tool: jm.Tool) -> list[str]:
    """Every reason not to play `preview` from joint angles q_now (6,) rad; empty when it is safe."""
    times = np.arange(len(preview.q)) * preview.dt
    dt = 1.0 / limits.control_rate_hz
    return [describe(v, dt) for v in validate(times, preview.q, tool, limits, q_now)]
