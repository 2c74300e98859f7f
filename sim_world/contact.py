"""Contact force on a comb pressed into the hair and the scalp, for the arm's simulator (100 Hz).

Along the comb's tooth tips (its x axis, through the tool origin) a few points are tested against
the analytic head: inside the hair layer the hair pushes back gently and stiffens as it is
compressed (up to HAIR_FULL_N when the tips reach the scalp); past the scalp, soft tissue over
bone stiffens fast (linear SCALP_N_PER_M with a cubic term at SCALP_STIFFEN_M), ~40 N at 1 cm.
The hair layer's thickness comes from the actual strands (hair_layer.py).
The force acts along the head's outward normal. One call costs well under a millisecond.

The law per tip (`tip_force_n`) and the tips' spacing (`tip_offsets`) live in common/comb.py, where
the trajectory service's preview estimate (services/trajectory/expected_force.py) takes them too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.comb import COMB_WIDTH_M, TIP_SAMPLES, tip_force_n, tip_offsets
from common.geometry import invert_pose

from .hair_layer import HairLayer
from .head import Head

_PROBE_M = 5e-4  # finite-difference step of the normal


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
