"""Kinematic model of the Kinova JACO 2, six joints, curved 60-degree wrist (j2n6s300).

Built from the classic Denavit-Hartenberg parameters that the arm's firmware uses (published in
Kinova's ROS driver, kinova_arm_kinematics.cpp). Joint angles are those the Kinova SDK reports,
converted to radians: DH angle theta_i = SIGN[i] * q_i + OFFSET[i]. A real arm's readings need no
translation anywhere in the system.

Frames (all 4x4 float64 homogeneous matrices mapping a local frame into the base frame, metres):
- base: Kinova's DH frame 0, origin at the bottom of the base, z up along joint 1.
- end effector ("flange" on the CLI): DH frame 6, on the hand's axis 0.16 m (D6) beyond the wrist,
  at the 3-finger hand's grasp point; z points out of the hand, away from the wrist.
- tool: a fixed transform from the end effector, `Tool.T_ee_tool`; the comb tool's origin is at its
  teeth tips, z along the teeth, y the direction it sweeps, x along its spine (see `comb_tool`).

The numpy functions here are the fast path (IK, timing, validation); `jaco_urdf.py` turns the same
parameters into a URDF for pytorch-kinematics, and the tests check that both agree.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from common.comb import COMB_TEETH_M

# DH parameters from the arm's firmware (metres, radians).
D1, D2, D3, D4, D5, D6, E2 = 0.2755, 0.41, 0.2073, 0.0741, 0.0741, 0.16, -0.0098
_HALF_WRIST = np.radians(60.0) / 2.0
_WRIST_RATIO = np.sin(_HALF_WRIST) / np.sin(2.0 * _HALF_WRIST)
DH_A = np.array([0.0, D2, 0.0, 0.0, 0.0, 0.0])
DH_D = np.array([
    D1,
    0.0,
    E2,
    -(D3 + _WRIST_RATIO * D4),
    -(_WRIST_RATIO * D4 + _WRIST_RATIO * D5),
    -(_WRIST_RATIO * D5 + D6),
])
DH_ALPHA = np.array([np.pi / 2, np.pi, np.pi / 2, 2 * _HALF_WRIST, 2 * _HALF_WRIST, np.pi])
SIGN = np.array([-1.0, 1.0, 1.0, 1.0, 1.0, 1.0])
OFFSET = np.array([0.0, -np.pi / 2, np.pi / 2, 0.0, -np.pi, np.pi / 2])

# Kinova's "home" position as the SDK reports it (275, 167.5, 57.5, 240, 82.5, 75 degrees).
HOME_Q = np.radians([275.0, 167.5, 57.5, 240.0, 82.5, 75.0])

N_JOINTS = 6
_COS_ALPHA, _SIN_ALPHA = np.cos(DH_ALPHA), np.sin(DH_ALPHA)
_EYE4 = np.eye(4)


@dataclass(frozen=True, kw_only=True)
class JointLimits:
    """Per-joint limits in the SDK convention (rad, rad/s, rad/s^2, rad/s^3).

    Ranges: joints 2 and 3 are bounded (Kinova's URDF: [47, 313] and [19, 341] degrees); joints
    1, 4, 5, 6 are continuous (lower = -inf, upper = +inf). Velocities are the URDF's (36 deg/s for
    joints 1-3, 48 deg/s for 4-6). Kinova publishes no acceleration or jerk limits; ours are chosen
    for an arm touching a head: at a ~0.7 m lever arm, 0.6 rad/s^2 is ~0.4 m/s^2 at the comb, and a
    jerk of 3 rad/s^3 takes 0.2 s to reach that acceleration, so every change of speed is gradual.
    """

    lower: np.ndarray = field(default_factory=lambda: np.radians([-np.inf, 47.0, 19.0, -np.inf, -np.inf, -np.inf]))
    upper: np.ndarray = field(default_factory=lambda: np.radians([np.inf, 313.0, 341.0, np.inf, np.inf, np.inf]))
    velocity: np.ndarray = field(default_factory=lambda: np.radians([36.0, 36.0, 36.0, 48.0, 48.0, 48.0]))
    acceleration: np.ndarray = field(default_factory=lambda: np.array([0.6, 0.6, 0.6, 0.8, 0.8, 0.8]))
    jerk: np.ndarray = field(default_factory=lambda: np.array([3.0, 3.0, 3.0, 4.0, 4.0, 4.0]))

    def __post_init__(self) -> None:
        for name in ("lower", "upper", "velocity", "acceleration", "jerk"):
            value = np.asarray(getattr(self, name), dtype=np.float64)
            if value.shape != (N_JOINTS,):
                raise ValueError(f"JointLimits.{name} must have {N_JOINTS} values, got shape {value.shape}")
            object.__setattr__(self, name, value)
        if np.any(self.lower >= self.upper):
            raise ValueError("JointLimits: every lower bound must be below its upper bound")
        if np.any(self.velocity <= 0) or np.any(self.acceleration <= 0) or np.any(self.jerk <= 0):
            raise ValueError("JointLimits: velocity, acceleration and jerk limits must be positive")

    @property
    def bounded(self) -> np.ndarray:
        """(6,) bool: which joints have a finite range (joints 2 and 3 on the JACO)."""
        return np.isfinite(self.lower) & np.isfinite(self.upper)


# The arm's own accelerations, as a multiple of the planned ones above. Kinova publishes none; at
# 3x (1.8 rad/s^2 on joints 1-3, ~1.3 m/s^2 at a 0.7 m lever) the JACO 2 is well within its
# actuators' torques, but this is an assumption to check on a real arm. Only giving way after a
# force trip (services/arm_jaco/give_way.py) uses more than the planned accelerations; the
# simulated arm is given this capability.
CAPABILITY_ACCELERATION_SCALE = 3.0


def arm_capability(planned: JointLimits | None = None) -> JointLimits:
    """What the arm itself can do: the planned limits' ranges, speeds and jerks, with
    CAPABILITY_ACCELERATION_SCALE times their accelerations."""
    planned = planned or JointLimits()
    return replace(planned, acceleration=planned.acceleration * CAPABILITY_ACCELERATION_SCALE)


@dataclass(frozen=True)
class Tool:
    """A rigid tool: its name and the 4x4 pose of the tool frame in the end-effector frame."""

    name: str
    T_ee_tool: np.ndarray

    def __post_init__(self) -> None:
        matrix = np.asarray(self.T_ee_tool, dtype=np.float64)
        if matrix.shape != (4, 4) or not np.allclose(matrix[3], [0, 0, 0, 1]):
            raise ValueError(f"Tool {self.name!r}: T_ee_tool must be a 4x4 homogeneous matrix")
        if not np.allclose(matrix[:3, :3] @ matrix[:3, :3].T, np.eye(3), atol=1e-9):
            raise ValueError(f"Tool {self.name!r}: the rotation part of T_ee_tool is not orthonormal")
        object.__setattr__(self, "T_ee_tool", matrix)


def comb_tool(handle_m: float = 0.10, teeth_m: float = COMB_TEETH_M, tilt_rad: float = 0.0) -> Tool:
    """A comb held by its handle along the hand's axis, as a person holds one; origin at the teeth tips.

    The spine runs along the hand's axis (tool x = end-effector z) and the teeth stick out sideways
    (tool z = end-effector -y); tool y = z cross x = end-effector -x is the direction the comb
    sweeps. The teeth tips' centre lies `handle_m` along the hand's axis and `teeth_m` along the
    teeth. Which side of the hand the teeth face only shifts joint 6 (it turns about the hand's
    axis), so this choice costs no reach. A comb pointing straight out of the hand (teeth along
    end-effector z) is a `Tool` too, but puts the wrist ~0.3 m farther from the head and reaches
    far less of it (KINEMATICS.md).

    `tilt_rad` > 0 raises the handle out of the hair: the hand's axis leans from the spine toward
    the teeth by that angle, so turning the comb about its teeth is partly a turn of joint 6. It
    helps strokes on the sides of the head and costs those seen from the front (KINEMATICS.md).
    """
    lean = np.array([np.cos(tilt_rad), 0.0, np.sin(tilt_rad)])  # the hand's axis, tool coordinates
    teeth = np.array([0.0, 0.0, 1.0])
    away = lean * (teeth @ lean) - teeth  # end-effector y: square to the hand, away from the teeth
    away /= np.linalg.norm(away)
    T_tool_ee = np.eye(4)
    T_tool_ee[:3, :3] = np.column_stack([np.cross(away, lean), away, lean])
    T_tool_ee[:3, 3] = -teeth_m * teeth - handle_m * lean
    return Tool("comb", np.linalg.inv(T_tool_ee))


def forward_kinematics_frames(q: np.ndarray) -> np.ndarray:
    """Poses of DH frames 0..6 for joint angles q (..., 6) in rad; returns (..., 7, 4, 4)."""
    q = np.asarray(q, dtype=np.float64)
    theta = SIGN * q + OFFSET
    ct, st = np.cos(theta), np.sin(theta)
    if q.size > _BATCH * N_JOINTS:
        return _frames_batched(ct.reshape(-1, N_JOINTS).T, st.reshape(-1, N_JOINTS).T).reshape(q.shape[:-1] + (N_JOINTS + 1, 4, 4))
    # Classic DH link transform Rz(theta) Tz(d) Tx(a) Rx(alpha), built for every joint at once.
    links = np.zeros(q.shape + (4, 4))
    links[..., 0, 0], links[..., 0, 1], links[..., 0, 2] = ct, -st * _COS_ALPHA, st * _SIN_ALPHA
    links[..., 1, 0], links[..., 1, 1], links[..., 1, 2] = st, ct * _COS_ALPHA, -ct * _SIN_ALPHA
    links[..., 2, 1], links[..., 2, 2] = _SIN_ALPHA, _COS_ALPHA
    links[..., 0, 3], links[..., 1, 3], links[..., 2, 3] = DH_A * ct, DH_A * st, DH_D
    links[..., 3, 3] = 1.0
    frames = np.empty(q.shape[:-1] + (N_JOINTS + 1, 4, 4))
    frames[..., 0, :, :] = _EYE4
    for i in range(N_JOINTS):
        frames[..., i + 1, :, :] = frames[..., i, :, :] @ links[..., i, :, :]
    return frames


_BATCH = 256  # above this many configurations `_frames_batched` is faster (~3x at 5000 samples, what validation sees)


def _frames_batched(ct: np.ndarray, st: np.ndarray) -> np.ndarray:
    """The same frames for many configurations, cos/sin of the DH angles (6, N): (N, 7, 4, 4).

    One 4x4 product per joint and configuration costs numpy ~0.4 us; here each entry of the product
    is one vector operation over all N configurations (the link's known zeros skipped).
    """
    ca, sa = _COS_ALPHA, _SIN_ALPHA
    out = np.zeros((N_JOINTS + 1, 4, 4, ct.shape[1]))  # frame, row, column, configuration
    out[0, 0, 0] = out[0, 1, 1] = out[0, 2, 2] = 1.0
    out[:, 3, 3] = 1.0
    for i in range(N_JOINTS):
        r0, r1, r2, p = out[i, :3, 0], out[i, :3, 1], out[i, :3, 2], out[i, :3, 3]
        x, y = r0 * ct[i] + r1 * st[i], r1 * ct[i] - r0 * st[i]  # the parent's x, y turned by theta
        out[i + 1, :3, 0] = x
        out[i + 1, :3, 1] = y * ca[i] + r2 * sa[i]
        out[i + 1, :3, 2] = r2 * ca[i] - y * sa[i]
        out[i + 1, :3, 3] = p + DH_A[i] * x + DH_D[i] * r2
    return np.moveaxis(out, -1, 0)


def forward_kinematics(q: np.ndarray, tool: Tool | None = None) -> np.ndarray:
    """Pose (..., 4, 4) of the end effector, or of `tool` when given, for q (..., 6) in rad."""
    pose = forward_kinematics_frames(q)[..., N_JOINTS, :, :]
    return pose if tool is None else pose @ tool.T_ee_tool


def jacobian(q: np.ndarray, tool: Tool | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Geometric Jacobian in the base frame and the pose, for q (..., 6) in rad.

    Returns (J (..., 6, 6), pose (..., 4, 4)): rows 0-2 map dq to the tool origin's linear velocity
    (m/s), rows 3-5 to its angular velocity (rad/s), both in base-frame axes.
    """
    frames = forward_kinematics_frames(q)
    pose = frames[..., N_JOINTS, :, :]
    if tool is not None:
        pose = pose @ tool.T_ee_tool
    # Joint i turns frame i about its parent's z axis; SIGN flips joint 1's direction.
    # Rows: (..., 3, joint) axes and levers, the layout J wants.
    axes = np.swapaxes(frames[..., :N_JOINTS, :3, 2], -1, -2) * SIGN
    lever = pose[..., :3, 3, None] - np.swapaxes(frames[..., :N_JOINTS, :3, 3], -1, -2)
    J = np.empty(np.shape(q)[:-1] + (6, N_JOINTS))
    ax, ay, az = axes[..., 0, :], axes[..., 1, :], axes[..., 2, :]
    lx, ly, lz = lever[..., 0, :], lever[..., 1, :], lever[..., 2, :]
    # axes x lever, written out: np.cross took 1.5-2.4x as long at the sizes IK uses (100 and 1 poses).
    J[..., 0, :], J[..., 1, :], J[..., 2, :] = ay * lz - az * ly, az * lx - ax * lz, ax * ly - ay * lx
    J[..., 3:, :] = axes
    return J, pose


def rotation_error(R_target: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Rotation vector (..., 3) of R_target R^T in base axes: the angular step from R to R_target."""
    dR = R_target @ np.swapaxes(R, -1, -2)
    skew = (dR - np.swapaxes(dR, -1, -2))[..., (2, 0, 1), (1, 2, 0)]  # (R32 - R23, R13 - R31, R21 - R12)
    cos_angle = np.clip((dR[..., 0, 0] + dR[..., 1, 1] + dR[..., 2, 2] - 1.0) / 2.0, -1.0, 1.0)
    angle = np.arccos(cos_angle)
    sin_angle = np.sqrt(1.0 - cos_angle * cos_angle)
    # Near 0 the ratio angle/(2 sin) tends to 1/2; near pi the skew part vanishes, so recover the
    # axis from the symmetric part instead.
    small = sin_angle < 1e-6
    scale = np.where(small, 0.5, angle / (2.0 * np.where(small, 1.0, sin_angle)))
    vector = skew * scale[..., None]
    near_pi = small & (cos_angle < 0)
    if np.any(near_pi):
        sym = (dR + np.eye(3)) / 2.0
        axis_index = np.argmax(np.diagonal(sym, axis1=-2, axis2=-1), axis=-1)
        axis = np.take_along_axis(sym, axis_index[..., None, None], axis=-1)[..., 0]
        axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
        vector = np.where(near_pi[..., None], axis * np.pi, vector)
    return vector


def rotation_from_vector(vector: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of rotation vectors (..., 3) (axis times angle, rad): Rodrigues."""
    vector = np.asarray(vector, dtype=np.float64)
    angle = np.linalg.norm(vector, axis=-1)[..., None, None]
    x, y, z = vector[..., 0], vector[..., 1], vector[..., 2]
    zero = np.zeros_like(x)
    skew = np.stack([np.stack([zero, -z, y], -1), np.stack([z, zero, -x], -1), np.stack([-y, x, zero], -1)], -2)
    # sin(a)/a and (1 - cos(a))/a^2, with their limits 1 and 1/2 at a = 0.
    safe = np.where(angle < 1e-9, 1.0, angle)
    first = np.where(angle < 1e-9, 1.0, np.sin(safe) / safe)
    second = np.where(angle < 1e-9, 0.5, (1.0 - np.cos(safe)) / safe**2)
    return np.eye(3) + first * skew + second * skew @ skew
