"""The groomed hair flow: the direction a freshly combed strand takes at any point near the head.

Strands are grown along this field (strands.py) and neatness is measured against it
(neatness.py), so "neat" means "as the style was groomed". Directions are head-frame unit vectors.
"""

from __future__ import annotations

import numpy as np

from .head import Head
from .style import HairStyle

_GRAVITY = np.array([0.0, 0.0, -1.0])
_PART_OFFSET_M = {"centre": 0.0, "left": 0.028, "right": -0.028}
_BIAS = {"down": (0.0, 0.0, 0.0), "back": (-1.3, 0.0, 0.3), "left": (0.0, 1.1, 0.0), "right": (0.0, -1.1, 0.0)}


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def groomed_flow(head: Head, style: HairStyle, p: np.ndarray, normals: np.ndarray | None = None) -> np.ndarray:
    """Unit flow directions (N, 3) at head-frame points p (N, 3).

    Gravity, plus: away from the parting on top of the head (or away from the crown when there
    is no parting, and behind the crown always), the style's sweep, and away from the face. Where
    the sum points into the head it is turned along the surface; where it points away (below the
    back of the skull) the hair leaves the head and hangs.
    """
    n = head.normal(p) if normals is None else normals
    s = head.params.scale
    crown = head.crown()
    radial = p - crown
    top = np.clip((p[:, 2] - 0.0 * s) / (0.09 * s), 0.0, 1.0)[:, None]
    if style.parting == "none":
        part = _unit(radial)
    else:
        side = np.sign(p[:, 1] - _PART_OFFSET_M[style.parting] * s + 1e-9)[:, None]
        along_part = side * np.array([0.0, 1.0, 0.0]) + np.array([-0.25, 0.0, 0.0])
        behind = np.clip((crown[0] + 0.01 * s - p[:, 0]) / (0.03 * s), 0.0, 1.0)[:, None]
        part = _unit((1.0 - behind) * _unit(along_part) + behind * _unit(radial))
    # Parting and sweep steer hair lying on the head, along its surface only; hair hanging clear
    # of it falls, except that hair is kept out of the face (it frames it, passing to the sides).
    contact = np.clip((0.03 * s - head.sdf(p)) / (0.015 * s), 0.0, 1.0)[:, None]
    steer = 1.6 * top * part + np.asarray(_BIAS[style.flow]) * np.maximum(top, 0.4)
    steer = contact * (steer - (steer * n).sum(-1, keepdims=True) * n)
    front = np.clip((p[:, 0] - 0.02 * s) / (0.04 * s), 0.0, 1.0)
    beside = np.clip(1.0 - np.abs(p[:, 1]) / (0.085 * s * head.params.width), 0.0, 1.0)
    face = (front * beside)[:, None] * np.stack(
        [-0.8 * np.ones(len(p)), 2.0 * np.sign(p[:, 1] + 1e-9), np.zeros(len(p))], -1
    )
    v = _GRAVITY + steer + face
    inward = np.minimum((v * n).sum(-1), 0.0)[:, None]
    return _unit(v - inward * n)
