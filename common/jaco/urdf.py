"""The j2n6s300 as a URDF string and a pytorch-kinematics chain, generated from `common.jaco.model`.

Each DH link Rz(theta) Tz(d) Tx(a) Rx(alpha) becomes: a joint about its parent's z axis (axis
sign = the SDK's angle sign), whose fixed origin holds the previous link's Tz Tx Rx and this
joint's angle offset. The joint variable is therefore the SDK angle q, as everywhere else.
Kept apart from `model.py` so that code which needs only numpy (the arm driver's validator)
does not import torch.
"""

from __future__ import annotations

import numpy as np

from common.jaco import model as jm

# pytorch-kinematics reads a missing <limit> lower/upper as 0 and would clamp continuous joints
# there, so continuous joints carry +-2 pi (Kinova's own URDF does the same); our solver and
# validator treat them as unbounded (`JointLimits`).
_CONTINUOUS_SPAN = 2 * np.pi
_EFFORT_N_M = (40.0, 80.0, 40.0, 20.0, 20.0, 20.0)


def _rz(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _link_fixed_part(i: int) -> np.ndarray:
    """Tz(d_i) Tx(a_i) Rx(alpha_i): the part of DH link i that does not move with its joint."""
    c, s = np.cos(jm.DH_ALPHA[i]), np.sin(jm.DH_ALPHA[i])
    return np.array([[1, 0, 0, jm.DH_A[i]], [0, c, -s, 0], [0, s, c, jm.DH_D[i]], [0, 0, 0, 1.0]])


def _origin_xml(T: np.ndarray) -> str:
    """<origin> for a 4x4 transform; URDF rpy means R = Rz(yaw) Ry(pitch) Rx(roll)."""
    R = T[:3, :3]
    pitch = np.arcsin(np.clip(-R[2, 0], -1.0, 1.0))
    if abs(np.cos(pitch)) > 1e-9:
        roll, yaw = np.arctan2(R[2, 1], R[2, 2]), np.arctan2(R[1, 0], R[0, 0])
    else:  # gimbal lock: only roll - yaw (or roll + yaw) is defined; put it all in roll
        roll, yaw = np.arctan2(-R[1, 2], R[1, 1]), 0.0
    xyz = " ".join(f"{v:.12g}" for v in T[:3, 3])
    rpy = " ".join(f"{v:.12g}" for v in (roll, pitch, yaw))
    return f'<origin xyz="{xyz}" rpy="{rpy}"/>'


def urdf(tool: jm.Tool | None = None, limits: jm.JointLimits | None = None) -> str:
    """URDF text of the arm; links base, link_1..link_6, end_effector and, with `tool`, the tool."""
    limits = limits or jm.JointLimits()
    parts = ['<?xml version="1.0"?>', '<robot name="j2n6s300">', '  <link name="base"/>']
    parent, fixed = "base", np.eye(4)
    for i in range(jm.N_JOINTS):
        child = f"link_{i + 1}"
        bounded = bool(limits.bounded[i])
        lower = limits.lower[i] if bounded else -_CONTINUOUS_SPAN
        upper = limits.upper[i] if bounded else _CONTINUOUS_SPAN
        parts += [
            f'  <link name="{child}"/>',
            f'  <joint name="joint_{i + 1}" type="{"revolute" if bounded else "continuous"}">',
            f'    <parent link="{parent}"/><child link="{child}"/>',
            f"    {_origin_xml(fixed @ _rz(jm.OFFSET[i]))}",
            f'    <axis xyz="0 0 {jm.SIGN[i]:.0f}"/>',
            f'    <limit lower="{lower:.12g}" upper="{upper:.12g}" '
            f'effort="{_EFFORT_N_M[i]:g}" velocity="{limits.velocity[i]:.12g}"/>',
            "  </joint>",
        ]
        parent, fixed = child, _link_fixed_part(i)
    parts += _fixed_link("end_effector", parent, fixed)
    if tool is not None:
        parts += _fixed_link(tool.name, "end_effector", tool.T_ee_tool)
    parts.append("</robot>")
    return "\n".join(parts)


def _fixed_link(name: str, parent: str, T: np.ndarray) -> list[str]:
    return [
        f'  <link name="{name}"/>',
        f'  <joint name="{name}_mount" type="fixed">',
        f'    <parent link="{parent}"/><child link="{name}"/>',
        f"    {_origin_xml(T)}",
        "  </joint>",
    ]


def pk_chain(tool: jm.Tool | None = None, limits: jm.JointLimits | None = None):
    """pytorch-kinematics SerialChain (float64) from the base to the end effector or the tool."""
    import pytorch_kinematics as pk
    import torch

    end = "end_effector" if tool is None else tool.name
    # The URDF parser stores joint origins in float32, so this chain agrees with the numpy model
    # to ~3e-7 (m, and rad), not to float64 precision.
    return pk.build_serial_chain_from_urdf(urdf(tool, limits), end).to(dtype=torch.float64)
