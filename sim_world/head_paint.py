"""Albedo of the head's surface: skin with eyes, brows and lips, clothing, and the hair-covered scalp.

Points are head-frame surface points; colours linear RGB. The scalp above the hairline is painted
as the dark inner layer of the hair mass (what shows between outer strands), so thin hair does not
reveal bright skin where a real head of hair would not.
"""

from __future__ import annotations

import numpy as np

from .appearance import Appearance
from .head import CLOTH, Head


def _smoothstep(e0: float, e1: float, x: np.ndarray) -> np.ndarray:
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _grain(q: np.ndarray, scale: float) -> np.ndarray:
    """Deterministic value noise in [-1, 1] from positions (skin pores, fabric weave)."""
    h = np.sin(q @ np.array([127.1, 311.7, 74.7]) * scale) * 43758.5453
    return 2.0 * (h - np.floor(h)) - 1.0


def scalp_cover(head: Head, p: np.ndarray) -> np.ndarray:
    """How much of each surface point is covered by the hair's inner layer, 0..1."""
    return _smoothstep(-0.003, 0.004, head.above_hairline_m(p)) * (head.material(p) != CLOTH)


def head_albedo(head: Head, p: np.ndarray, app: Appearance, hair_rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) albedo and (N,) scalp cover of head-frame surface points p (N, 3)."""
    s = head.params.scale
    q = p / np.array([s, s * head.params.width, s])
    x, y, z, ay = q[:, 0], q[:, 1], q[:, 2], np.abs(q[:, 1])
    skin = app.skin_rgb * (1.0 + 0.05 * _grain(q, 900.0))[:, None]
    face = x > 0.055
    # Cheeks a little redder, lips redder and darker.
    cheek = face * np.exp(-(((ay - 0.04) / 0.015) ** 2 + ((z + 0.04) / 0.015) ** 2))
    skin = skin * (1.0 + cheek[:, None] * np.array([0.08, -0.05, -0.05]))
    lip = face * _smoothstep(1.0, 0.6, ((y / 0.021) ** 2 + ((z + 0.086) / 0.0065) ** 2))
    skin = skin * (1.0 - lip[:, None] * np.array([0.15, 0.45, 0.4]))
    eye_r = ((ay - 0.031) / 0.0115) ** 2 + ((z + 0.006) / 0.0052) ** 2
    socket = face * np.exp(-eye_r / 3.0)  # eye sockets are shadowed
    skin = skin * (1.0 - 0.35 * socket[:, None])
    eye = face * (eye_r < 1.0)
    iris = eye & (((ay - 0.031) / 0.0048) ** 2 + ((z + 0.006) / 0.0048) ** 2 < 1.0)
    skin[eye] = np.array([0.42, 0.38, 0.35])
    skin[iris] = np.array([0.06, 0.04, 0.025])
    brow_z = 0.021 - 0.006 * ((ay - 0.032) / 0.022) ** 2
    brow = face * (np.abs(z - brow_z) < 0.0035) * (ay > 0.011) * (ay < 0.054)
    skin[brow > 0] = hair_rgb * 0.8
    stripes = 0.0 if app.cloth_stripe_m == 0 else np.floor(z * s / app.cloth_stripe_m) % 2
    cloth = app.cloth_rgb + np.asarray(stripes)[..., None] * (app.cloth_rgb2 - app.cloth_rgb)
    cloth = cloth * (1.0 + 0.06 * _grain(q, 3000.0))[:, None]
    is_cloth = head.material(p) == CLOTH
    albedo = np.where(is_cloth[:, None], cloth, skin)
    cover = scalp_cover(head, p)
    inner = hair_rgb * 0.45 * (1.0 + 0.1 * _grain(q, 2000.0))[:, None]
    return albedo + cover[:, None] * (inner - albedo), cover
