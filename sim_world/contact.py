"""Contact force on a comb pressed into the hair and the scalp, for the arm's simulator (100 Hz).

Along the comb's tooth tips (its x axis, through the tool origin) a few points are tested against
the analytic head: inside the hair layer the hair pushes back gently and stiffens as it is
compressed (up to HAIR_FULL_N when the tips reach the scalp); past the scalp, soft tissue over
bone stiffens fast (linear SCALP_N_PER_M with a cubic term at SCALP_STIFFEN_M), ~40 N at 1 cm.
The hair layer's thickness comes from the actual strands (hair_layer.py).
The force acts along the head's outward normal. One call costs well under a millisecond.

The law per tip (`tip_force_n`) and the tips' spacing (`tip_offsets`) are also what the trajectory
service's preview estimate uses (services/trajectory/expected_force.py): one force model.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .camera import invert_pose
from .hair_layer import HairLayer
from .head import Head

HAIR_FULL_N = 3.0  # hair fully compressed under the comb (the paper's strokes peaked < 5 N)
SCALP_N_PER_M = 600.0
SCALP_STIFFEN_M = 0.004
TIP_SAMPLES = 5
COMB_WIDTH_M = 0.06  # the simulated comb's row of teeth (the sim arm's comb)
_PROBE_M = 5e-4  # finite-difference step of the normal


def tip_offsets(width_m: float) -> np.ndarray:
    """(TIP_SAMPLES,) positions (m) of the tested tips along the comb's x axis, centred on its origin."""
    return np.linspace(-0.5, 0.5, TIP_SAMPLES) * width_m


def tip_force_n(depth_m: np.ndarray, layer_m: np.ndarray) -> np.ndarray:
    """Force (N) on each tip `depth_m` below the top of a hair layer `layer_m` thick (>= 1e-4 m):
    the compressed hair up to the scalp, then the scalp beyond it; 0 above the hair."""
    layer_m = np.maximum(layer_m, 1e-4)
    hair = np.clip(depth_m / layer_m, 0.0, 1.0)
    scalp = np.maximum(depth_m - layer_m, 0.0)
    return HAIR_FULL_N * hair**1.5 + SCALP_N_PER_M * scalp * (1.0 + (scalp / SCALP_STIFFEN_M) ** 2)


@dataclass(frozen=True)
class Contact:
    """force_n: magnitude (N); force_base (3,): force on the comb, base frame; hair_depth_m: how far
    the tips are inside the hair layer; scalp_depth_m: how far past the scalp (0 if not)."""

    force_n: float
    force_base: np.ndarray
    hair_depth_m: float
    scalp_depth_m: float


class ContactModel:
    """Force on a comb at a pose, for one head and its current hair."""

    def __init__(self, head: Head, layer: HairLayer) -> None:
        self.head, self.layer = head, layer

    def force(self, T_base_comb: np.ndarray, T_base_head: np.ndarray, width_m: float = COMB_WIDTH_M) -> Contact:
        """Contact of a comb (tool frame as in combing.py) of `width_m` with the head at T_base_head."""
        T = invert_pose(T_base_head) @ T_base_comb
        tips = T[:3, 3] + tip_offsets(width_m)[:, None] * T[:3, 0]
        # One field evaluation for the tips and the six gradient probes around each.
        probes = (tips[None] + np.concatenate([np.eye(3), -np.eye(3)])[:, None] * _PROBE_M).reshape(-1, 3)
        field = self.head.scalp_sdf(np.concatenate([tips, probes]))
        d, g = field[:TIP_SAMPLES], field[TIP_SAMPLES:].reshape(6, TIP_SAMPLES)
        layer = np.maximum(self.layer.thickness(tips), 1e-4)
        scalp = np.maximum(-d, 0.0)
        f = tip_force_n(layer - d, layer)
        magnitude = float(f.mean())
        if magnitude == 0.0:
            return Contact(0.0, np.zeros(3), 0.0, 0.0)
        n = (g[:3] - g[3:]).T[f > 0].sum(0)
        n_base = T_base_head[:3, :3] @ (n / np.linalg.norm(n))
        return Contact(
            force_n=magnitude,
            force_base=magnitude * n_base,
            hair_depth_m=float(np.clip(layer - d, 0.0, layer).max()),
            scalp_depth_m=float(scalp.max()),
        )
