"""The trajectory validator: one pure check used by the planner and again by the arm driver.

It judges a sampled joint trajectory only by what the driver receives (sample times and joint
angles, SDK convention), never by the planner's own velocity or acceleration arrays:

- sampling: times start at 0 and step exactly 1/control_rate; angles are finite, shape (M, 6);
- joint ranges of the bounded joints (2 and 3);
- velocity, acceleration and jerk per joint by finite differences of the samples. The arm rests
  before and after a trajectory, so the samples are padded with their first and last state:
  a trajectory that starts or ends moving shows up as a jump;
- comb speed (finite differences of the tool origin's positions; with a speed zone, the limit
  where the comb is: speed_zone.py), a workspace box for the tool
  origin, and optionally a keep-out sphere around the head, a keep-out cylinder for the torso and
  a keep-out for the comb's teeth (skull and neck) and one for the comb (the face);
- maximum duration; first sample close to the arm's current joint angles.

Finite differences are weighted averages of the true derivative over the window, so a
trajectory within its limits passes; `relative_tolerance` absorbs floating-point error only.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from enum import Enum

import numpy as np

from common.jaco import model as jm
from common.jaco.speed_zone import SpeedZone, comb_speed_limit


class ViolationKind(str, Enum):
    SAMPLING = "sampling"
    JOINT_RANGE = "joint_range"
    VELOCITY = "velocity"
    ACCELERATION = "acceleration"
    JERK = "jerk"
    COMB_SPEED = "comb_speed"
    WORKSPACE = "workspace"
    HEAD_KEEP_OUT = "head_keep_out"
    BODY_KEEP_OUT = "body_keep_out"
    SKULL_KEEP_OUT = "skull_keep_out"
    FACE_KEEP_OUT = "face_keep_out"
    DURATION = "duration"
    START_STATE = "start_state"


@dataclass(frozen=True)
class Violation:
    """The worst offence of one kind (per joint, for joint checks): at which sample, how bad."""

    kind: ViolationKind
    sample: int
    joint: int | None  # 0-based joint index; None for Cartesian and whole-trajectory checks
    value: float
    limit: float

    def __str__(self) -> str:
        where = f"joint {self.joint + 1}, " if self.joint is not None else ""
        return f"{self.kind.value}: {where}sample {self.sample}: {self.value:.6g} exceeds {self.limit:.6g}"


@dataclass(frozen=True)
class HeadKeepOut:
    """A sphere (base frame, m) the arm's links must stay out of; the comb may enter it by `comb_depth_m`.

    The links are the polyline through the DH frame origins 0..6, which stays within a few cm of
    the real links: a guard against a forearm or hand sweeping through the head, not a collision
    checker.
    """

    centre: np.ndarray
    radius_m: float
    comb_depth_m: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre", np.asarray(self.centre, dtype=np.float64).reshape(3))
        if self.radius_m <= 0 or not 0 <= self.comb_depth_m < self.radius_m:
            raise ValueError("HeadKeepOut: radius must be > 0 and comb depth in [0, radius)")


@dataclass(frozen=True)
class BodyKeepOut:
    """The person's shoulders and chest: an upright elliptic cylinder (base frame, m) from `top` down,
    which the arm's links (the polyline of `HeadKeepOut`) must stay out of. The comb may go there:
    long hair lies over the shoulders, and the hand is held 3 cm or more above the teeth.

    The person faces +x, so `half_depth_m` runs along base x (chest to back) and `half_width_m`
    along y (shoulder to shoulder); `top` is the centre of its top face. Without it, about a
    quarter of the plans found for the default scene took the elbow within 4 cm of the simulated
    person's chest or shoulders, most of them through it (KINEMATICS.md).
    """

    top: np.ndarray
    half_depth_m: float
    half_width_m: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "top", np.asarray(self.top, dtype=np.float64).reshape(3))
        if self.half_depth_m <= 0 or self.half_width_m <= 0:
            raise ValueError("BodyKeepOut: half depth and half width must be > 0")

    @classmethod
    def below_head(cls, head_centre: np.ndarray) -> BodyKeepOut:
        """An adult's torso under a head centred at `head_centre`, as sim_world/head.py models
        it (shoulders from 0.19 m below the centre, 0.225 m either side; chest 0.115 m deep around
        3 cm behind the centre): the top 2 cm above the shoulders, 1.5 cm beyond them either
        side, 3.5 cm beyond chest and back."""
        return cls(np.asarray(head_centre, dtype=np.float64) + [-0.03, 0.0, -0.17], 0.15, 0.24)

    def intrusion(self, points: np.ndarray) -> np.ndarray:
        """How far (m) each point (..., 3) lies inside the cylinder; <= 0 outside."""
        return self.intrusion_xyz(points[..., 0], points[..., 1], points[..., 2])

    def intrusion_xyz(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        """`intrusion` of points given as their coordinate arrays (each of one shape)."""
        u, v = (x - self.top[0]) / self.half_depth_m, (y - self.top[1]) / self.half_width_m
        radial = np.sqrt(u * u + v * v)  # np.hypot took 8x as long on the validator's ~90,000 points
        return np.minimum(self.top[2] - z, (1.0 - radial) * min(self.half_depth_m, self.half_width_m))


def comb_points(tool_poses: np.ndarray, half_width_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The x, y and z coordinates, each (3, M), of the tool origin and the two ends of the teeth
    (`half_width_m` along tool x) of tool poses (M, 4, 4). Per coordinate: numpy's loops over a
    last axis of 3 are slow."""
    ends = np.array([-1.0, 0.0, 1.0])[:, None] * half_width_m
    x, y, z = (tool_poses[None, :, axis, 3] + ends * tool_poses[None, :, axis, 0] for axis in range(3))
    return x, y, z


@dataclass(frozen=True)
class SkullKeepOut:
    """The skull and the neck under the hair, which the comb's teeth may enter by at most `allowance_m`:
    an adult's cranium (an ellipsoid) and neck (a capsule) as sim_world/head.py models them
    at scale 1, upright, around the head centre `centre` (base frame, m; the person faces +x).

    The comb is checked at its tool origin and at the two ends of its row of teeth (`comb_half_width_m`
    along tool x): a straight comb meets a curved head with an end first. The head sphere keeps the
    links away but lies inside the crown (the simulated cranium reaches 0.118 m above the head centre,
    the sphere 0.09 m): with it alone, transits from HOME on the left view ran the comb 3.6 cm into
    the simulated scalp, and strokes down onto the neck dug a comb end 1.5 cm into it
    (KINEMATICS.md). The allowance absorbs the model's error on a real head; a deliberate press
    past the scalp (the force-stop tests) needs the check off.
    """

    centre: np.ndarray
    allowance_m: float = 0.003
    comb_half_width_m: float = 0.03

    CRANIUM_OFFSET = (-0.012, 0.0, 0.018)  # head.py's cranium ellipsoid, head frame
    CRANIUM_AXES = (0.098, 0.077, 0.100)
    NECK = ((-0.018, 0.0, -0.06), (-0.022, 0.0, -0.26), 0.056)  # head.py's neck capsule: ends, radius

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre", np.asarray(self.centre, dtype=np.float64).reshape(3))
        if self.allowance_m < 0 or self.comb_half_width_m < 0:
            raise ValueError("SkullKeepOut: the allowance and the comb's half width must be >= 0")

    @classmethod
    def of_head(cls, head_centre: np.ndarray) -> SkullKeepOut:
        return cls(np.asarray(head_centre, dtype=np.float64))

    def intrusion(self, points: np.ndarray) -> np.ndarray:
        """About how far (m) each point (..., 3) lies inside the cranium or the neck (exact on their
        surfaces); <= 0 outside both."""
        points = np.asarray(points, dtype=np.float64)
        return self.intrusion_xyz(points[..., 0], points[..., 1], points[..., 2])

    def intrusion_xyz(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        """`intrusion` of points given as their coordinate arrays (each of one shape)."""
        local = [c - centre for c, centre in zip((x, y, z), self.centre)]  # head frame axes, at its centre
        d = [(c - offset) / axis for c, offset, axis in zip(local, self.CRANIUM_OFFSET, self.CRANIUM_AXES)]
        k0 = np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        scaled = [c / axis for c, axis in zip(d, self.CRANIUM_AXES)]
        cranium = -k0 * (k0 - 1.0) / np.maximum(np.sqrt(scaled[0] ** 2 + scaled[1] ** 2 + scaled[2] ** 2), 1e-9)
        top, bottom, radius = self.NECK
        axis = [b - t for b, t in zip(bottom, top)]
        rel = [c - t for c, t in zip(local, top)]
        along = np.clip((rel[0] * axis[0] + rel[1] * axis[1] + rel[2] * axis[2]) / sum(a * a for a in axis), 0.0, 1.0)
        off = [r - along * a for r, a in zip(rel, axis)]
        neck = radius - np.sqrt(off[0] * off[0] + off[1] * off[1] + off[2] * off[2])
        return np.maximum(cranium, neck)

    def comb_intrusion(self, tool_poses: np.ndarray) -> np.ndarray:
        """(M,) the deepest of the tool origin and the two ends of the teeth, for tool poses (M, 4, 4)."""
        return np.max(self.intrusion_xyz(*comb_points(tool_poses, self.comb_half_width_m)), axis=0)


@dataclass(frozen=True)
class FaceKeepOut:
    """The face, which no part of the comb may enter, whatever the hair mask says: the front of an
    adult's head from the chin up to just under the front hairline, in front of the ears, and as
    far out as a comb touching it reaches (base frame, m; upright around the head centre `centre`,
    the person facing +x, as the other keep-outs).

    In the head frame: azimuth within `half_angle_deg` of +x, height between `bottom_m` and
    `top_m`, and horizontal distance from the head's vertical axis at most `reach_m`. The simulated
    head (sim_world/head.py) has its front hairline 0.052 m above the centre (0.040 m at 62 deg),
    its chin near -0.135 m, its nose tip 0.112 m out and its ears at 96 deg: a comb on the hair
    above the forehead or beside the ears stays outside; one on the brow, the cheeks or the nose
    does not. The comb is checked as the skull keep-out checks it (tool origin and both ends of the
    teeth).
    """

    centre: np.ndarray
    half_angle_deg: float = 60.0
    top_m: float = 0.04
    bottom_m: float = -0.16
    reach_m: float = 0.16
    comb_half_width_m: float = 0.03

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre", np.asarray(self.centre, dtype=np.float64).reshape(3))
        if not (0 < self.half_angle_deg < 180 and self.bottom_m < self.top_m and self.reach_m > 0):
            raise ValueError("FaceKeepOut: the half angle must be in (0, 180) deg, bottom below top and reach > 0")

    @classmethod
    def of_head(cls, head_centre: np.ndarray) -> FaceKeepOut:
        return cls(np.asarray(head_centre, dtype=np.float64))

    def intrusion(self, points: np.ndarray) -> np.ndarray:
        """How far (m) each point (..., 3) lies inside the face region (its nearest side); <= 0 outside."""
        points = np.asarray(points, dtype=np.float64)
        return self.intrusion_xyz(points[..., 0], points[..., 1], points[..., 2])

    def intrusion_xyz(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        """`intrusion` of points given as their coordinate arrays (each of one shape)."""
        u, v, h = x - self.centre[0], y - self.centre[1], z - self.centre[2]
        r = np.sqrt(u * u + v * v)
        # the distance to the side planes of the wedge: r sin(half angle - azimuth), signed
        side = r * np.sin(np.radians(self.half_angle_deg) - np.abs(np.arctan2(v, u)))
        side = np.where(np.abs(np.arctan2(v, u)) < np.radians(self.half_angle_deg) + np.pi / 2, side, -r)
        return np.minimum(np.minimum(side, self.reach_m - r), np.minimum(self.top_m - h, h - self.bottom_m))

    def comb_intrusion(self, tool_poses: np.ndarray) -> np.ndarray:
        """(M,) the deepest of the tool origin and the two ends of the teeth, for tool poses (M, 4, 4)."""
        return np.max(self.intrusion_xyz(*comb_points(tool_poses, self.comb_half_width_m)), axis=0)


@dataclass(frozen=True, kw_only=True)
class SafetyLimits:
    workspace_min: np.ndarray  # (3,) m, base frame, bounds on the tool origin
    workspace_max: np.ndarray
    joints: jm.JointLimits = field(default_factory=jm.JointLimits)
    comb_speed_m_s: float = 0.05
    max_duration_s: float = 60.0
    start_tolerance_rad: float = 0.01
    control_rate_hz: float = 100.0
    head: HeadKeepOut | None = None
    body: BodyKeepOut | None = None
    skull: SkullKeepOut | None = None
    face: FaceKeepOut | None = None
    speed_zone: SpeedZone | None = None  # None: the comb speed everywhere
    relative_tolerance: float = 1e-6

    def __post_init__(self) -> None:
        for name in ("workspace_min", "workspace_max"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=np.float64).reshape(3))
        if np.any(self.workspace_min >= self.workspace_max):
            raise ValueError("SafetyLimits: workspace_min must be below workspace_max on every axis")
        if self.comb_speed_m_s <= 0 or self.max_duration_s <= 0 or self.control_rate_hz <= 0:
            raise ValueError("SafetyLimits: comb speed, maximum duration and control rate must be positive")

    def comb_speed_limit(self, points: np.ndarray) -> np.ndarray:
        """(N,) the comb's speed limit (m/s) at comb positions (N, 3)."""
        return comb_speed_limit(self.speed_zone, self.comb_speed_m_s, points)


def workspace_around(centre: np.ndarray, half_extent_m: float = 0.35) -> tuple[np.ndarray, np.ndarray]:
    """(workspace_min, workspace_max) of a cube of half side `half_extent_m` around `centre`."""
    centre = np.asarray(centre, dtype=np.float64)
    return centre - half_extent_m, centre + half_extent_m


def _worst(
    kind: ViolationKind,
    excess: np.ndarray,
    values: np.ndarray,
    limit: np.ndarray | float,
    per_joint: bool,
    offset: int = 0,
    last: int | None = None,
) -> list[Violation]:
    """One violation per column of `excess` (R, C) that is positive anywhere, at its worst row.

    Row r is reported as sample r - offset, clipped to [0, last] (rows of padded finite
    differences map onto the samples they straddle).
    """
    found = []
    limit = np.broadcast_to(np.asarray(limit, dtype=np.float64), excess.shape[1:])
    for column in np.flatnonzero(np.any(excess > 0, axis=0)):
        row = int(np.argmax(excess[:, column]))
        sample = int(np.clip(row - offset, 0, len(excess) - 1 if last is None else last))
        found.append(Violation(kind, sample, int(column) if per_joint else None, float(values[row, column]), float(limit[column])))
    return found


def _link_points(frames: np.ndarray, per_segment: int = 5) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points along the polyline through the DH frame origins, frames (M, 7, 4, 4): their x, y and
    z coordinates, each (P, M). Samples run along the last axis: numpy's loops over a short last
    axis (the 3 coordinates, the ~30 points) cost several times as much per element (a minimum
    over the 31 points of 2750 samples: 10x)."""
    t = np.linspace(0.0, 1.0, per_segment, endpoint=False)[None, :, None]
    out = []
    for axis in range(3):
        origin = np.ascontiguousarray(frames[:, :, axis, 3].T)  # (7, M)
        along = (origin[:-1, None] + np.diff(origin, axis=0)[:, None] * t).reshape(-1, origin.shape[1])
        out.append(np.concatenate([along, origin[-1:]]))
    return out[0], out[1], out[2]


def validate(
    times: np.ndarray, q: np.ndarray, tool: jm.Tool | None, limits: SafetyLimits, q_current: np.ndarray | None = None
) -> list[Violation]:
    """Every violation of `limits` by the trajectory (times (M,), q (M, 6)); empty when it is safe."""
    times, q = np.asarray(times, dtype=np.float64), np.asarray(q, dtype=np.float64)
    dt = 1.0 / limits.control_rate_hz
    if q.ndim != 2 or q.shape[1] != jm.N_JOINTS or len(q) == 0 or times.shape != (len(q),):
        return [Violation(ViolationKind.SAMPLING, 0, None, float(q.size), float(jm.N_JOINTS))]
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(times))):
        return [Violation(ViolationKind.SAMPLING, int(np.argmin(np.all(np.isfinite(q), axis=1))), None, float("nan"), 0.0)]
    drift = np.abs(times - np.arange(len(times)) * dt)  # the driver plays sample k at k * dt
    if np.max(drift) > 1e-6:
        return [Violation(ViolationKind.SAMPLING, int(np.argmax(drift)), None, float(np.max(drift)), 1e-6)]
    grow = 1.0 + limits.relative_tolerance
    j = limits.joints
    violations = _joint_range(q, limits)
    padded = np.vstack([np.repeat(q[:1], 3, axis=0), q, np.repeat(q[-1:], 3, axis=0)])
    derivatives = ((1, ViolationKind.VELOCITY, j.velocity), (2, ViolationKind.ACCELERATION, j.acceleration), (3, ViolationKind.JERK, j.jerk))
    for order, kind, limit in derivatives:
        rate = np.abs(np.diff(padded, n=order, axis=0)) / dt**order
        violations += _worst(kind, rate - limit * grow, rate, limit, per_joint=True, offset=3 - order // 2, last=len(q) - 1)
    frames = jm.forward_kinematics_frames(q)
    tool_poses = frames[:, -1] if tool is None else frames[:, -1] @ tool.T_ee_tool
    tips = tool_poses[:, :3, 3]
    speed = np.linalg.norm(np.diff(tips, axis=0), axis=1)[:, None] / dt
    allowed = limits.comb_speed_limit(tips)
    allowed = np.minimum(allowed[:-1], allowed[1:])[:, None]  # a step is held to the lower of its ends' limits
    violations += [replace(v, limit=float(allowed[v.sample, 0]))
                   for v in _worst(ViolationKind.COMB_SPEED, speed - allowed * grow, speed, 0.0, per_joint=False)]
    violations += _placement(frames, tool_poses, limits)
    if times[-1] > limits.max_duration_s:
        violations.append(Violation(ViolationKind.DURATION, len(times) - 1, None, float(times[-1]), limits.max_duration_s))
    if q_current is not None:
        offset = np.abs(q[0] - np.asarray(q_current, dtype=np.float64))[None]
        tolerance = limits.start_tolerance_rad
        violations += _worst(ViolationKind.START_STATE, offset - tolerance, offset, tolerance, per_joint=True)
    return violations


def pose_violations(q: np.ndarray, tool: jm.Tool | None, limits: SafetyLimits) -> list[Violation]:
    """The checks of `validate` that judge each joint configuration alone (joint range, workspace,
    head, body, skull, face), on joint angles q (M, 6) in any order: `sample` is a row of q. The planner
    screens an untimed joint path with these before it spends time timing it."""
    q = np.asarray(q, dtype=np.float64)
    frames = jm.forward_kinematics_frames(q)
    tool_poses = frames[:, -1] if tool is None else frames[:, -1] @ tool.T_ee_tool
    return _joint_range(q, limits) + _placement(frames, tool_poses, limits)


def _joint_range(q: np.ndarray, limits: SafetyLimits) -> list[Violation]:
    """The bounded joints' worst excursion past either end of their range, per joint and end."""
    j, found = limits.joints, []
    bounded = np.where(j.bounded)[0]
    below, above = j.lower[bounded] - q[:, bounded], q[:, bounded] - j.upper[bounded]
    for column, joint in enumerate(bounded):
        for excess, limit in ((below[:, column], j.lower[joint]), (above[:, column], j.upper[joint])):
            if np.any(excess > 1e-9):
                sample = int(np.argmax(excess))
                found.append(Violation(ViolationKind.JOINT_RANGE, sample, int(joint), float(q[sample, joint]), float(limit)))
    return found


def _placement(frames: np.ndarray, tool_poses: np.ndarray, limits: SafetyLimits) -> list[Violation]:
    """Where the arm is, per sample: tool origin in the workspace box; links and comb outside the
    head, body, skull and face keep-outs. frames (M, 7, 4, 4) DH frames, tool_poses (M, 4, 4)."""
    tips = tool_poses[:, :3, 3]
    # Workspace: value = how far (m) the tool origin leaves the box, on its worst axis.
    outside = np.max(np.maximum(limits.workspace_min - tips, tips - limits.workspace_max), axis=1, keepdims=True)
    found = _worst(ViolationKind.WORKSPACE, outside, outside, 0.0, per_joint=False)
    x, y, z = _link_points(frames) if limits.head is not None or limits.body is not None else (None, None, None)
    if limits.head is not None:
        head = limits.head
        cx, cy, cz = head.centre
        nearest = np.min((x - cx) ** 2 + (y - cy) ** 2 + (z - cz) ** 2, axis=0)  # squared: one root a sample
        link_gap = np.sqrt(nearest) - head.radius_m
        tip_gap = np.linalg.norm(tips - head.centre, axis=1) - (head.radius_m - head.comb_depth_m)
        intrusion = -np.minimum(link_gap, tip_gap)[:, None]  # m inside the allowed surface
        found += _worst(ViolationKind.HEAD_KEEP_OUT, intrusion, intrusion, 0.0, per_joint=False)
    if limits.body is not None:
        inside = np.max(limits.body.intrusion_xyz(x, y, z), axis=0)[:, None]
        found += _worst(ViolationKind.BODY_KEEP_OUT, inside, inside, 0.0, per_joint=False)
    if limits.skull is not None:
        inside = limits.skull.comb_intrusion(tool_poses)[:, None]
        found += _worst(ViolationKind.SKULL_KEEP_OUT, inside - limits.skull.allowance_m, inside,
                        limits.skull.allowance_m, per_joint=False)
    if limits.face is not None:
        inside = limits.face.comb_intrusion(tool_poses)[:, None]
        found += _worst(ViolationKind.FACE_KEEP_OUT, inside, inside, 0.0, per_joint=False)
    return found
