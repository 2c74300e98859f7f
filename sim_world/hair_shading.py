"""Shading of hair strands and skin: Kajiya-Kay hair with two shifted highlights, Lambert skin.

Hair highlights depend on the strand direction relative to light and eye (the primary, white,
shifted towards the root; the secondary, tinted by the hair, towards the tip), which is what makes
the flow of the hair visible in a photograph. All colours are linear RGB; vectors camera frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Lighting:
    """Directional lights (unit vectors towards each light, camera frame) with linear RGB power."""

    key_dir: np.ndarray
    key_rgb: np.ndarray
    fill_dir: np.ndarray
    fill_rgb: np.ndarray
    ambient_rgb: np.ndarray


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def shade_hair(
    tangent: np.ndarray,
    normal: np.ndarray,
    view: np.ndarray,
    albedo: np.ndarray,
    occlusion: np.ndarray,
    light: Lighting,
    shine: float = 1.0,
) -> np.ndarray:
    """Linear RGB (N, 3) of hair vertices.

    tangent, normal (N, 3): strand direction and the head's outward normal there; view (N, 3):
    unit vectors from the vertex to the eye; albedo (N, 3); occlusion (N,) in [0, 1], 1 = fully
    exposed outer hair, 0 = deep in the hair mass.
    """
    out = light.ambient_rgb * albedo * (0.3 + 0.7 * occlusion[:, None])
    for direction, power in ((light.key_dir, light.key_rgb), (light.fill_dir, light.fill_rgb)):
        tl = tangent @ direction
        # Hair on the far side of the head from the light is in the head's shadow.
        facing = np.clip(0.25 + 0.75 * (normal @ direction), 0.0, 1.0) * occlusion
        diffuse = np.sqrt(np.clip(1.0 - tl * tl, 0.0, 1.0))
        half = _unit(direction + view)
        t1 = _unit(tangent - 0.12 * normal)  # primary highlight shifted towards the root
        t2 = _unit(tangent + 0.18 * normal)  # secondary, through the fibre, towards the tip
        s1 = np.sqrt(np.clip(1.0 - (t1 * half).sum(-1) ** 2, 0.0, 1.0)) ** 90
        s2 = np.sqrt(np.clip(1.0 - (t2 * half).sum(-1) ** 2, 0.0, 1.0)) ** 25
        spec = 0.16 * shine * s1[:, None] + 0.45 * shine * s2[:, None] * np.sqrt(albedo)
        out = out + power * facing[:, None] * (albedo * diffuse[:, None] + spec)
    return out


def shade_lambert(
    normal: np.ndarray, view: np.ndarray, albedo: np.ndarray, light: Lighting, gloss: float = 0.04
) -> np.ndarray:
    """Linear RGB (N, 3) of skin or cloth: wrapped Lambert (soft, skin-like) plus a faint sheen."""
    out = light.ambient_rgb * albedo
    for direction, power in ((light.key_dir, light.key_rgb), (light.fill_dir, light.fill_rgb)):
        wrap = np.clip((normal @ direction + 0.25) / 1.25, 0.0, 1.0)
        half = _unit(direction + view)
        sheen = gloss * np.clip((normal * half).sum(-1), 0.0, 1.0) ** 30
        out = out + power * (albedo * wrap[:, None] + sheen[:, None])
    return out
