"""The comb the arm holds, how hard hair and scalp push back on its teeth, and the hard cap on that force.

The contact law is one model with one set of constants for both its users: the trajectory
service's expected force (a preview's estimate, from the measured hair surface) and the simulated
world's contact force (sim_world/contact.py). Along the comb's row of teeth a few tips are
tested: inside the hair layer the hair pushes back gently and stiffens as it is compressed (up
to HAIR_FULL_N when the tips reach the scalp); past the scalp, soft tissue over bone stiffens
fast (linear SCALP_N_PER_M with a cubic term at SCALP_STIFFEN_M), ~40 N at 1 cm.
"""

from __future__ import annotations

import numpy as np

FORCE_HARD_CAP_N = 15.0  # the seed paper's measured maximum on a head: no setting or message goes above it
COMB_WIDTH_M = 0.06  # the comb's row of teeth
COMB_TEETH_M = 0.03  # the teeth's length, from the spine to the tips (jaco.model.comb_tool)
HAIR_FULL_N = 3.0  # hair fully compressed under the comb (the paper's strokes peaked < 5 N)
SCALP_N_PER_M = 600.0
SCALP_STIFFEN_M = 0.004
TIP_SAMPLES = 5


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
