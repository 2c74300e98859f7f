"""Domain randomisation: lighting, skin tone, clothing, background and camera response, per seed.

Levels: "none" is a fixed studio (white backdrop, neutral light, like the paper's wig videos);
"mild" varies a little (the live demo); "full" varies widely, so that a network trained on these
images learns hair rather than this renderer's look.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .hair_shading import Lighting

LEVELS = ("none", "mild", "full")
# Skin albedo, linear RGB, from very light to very dark.
_SKIN = np.array([[0.62, 0.43, 0.34], [0.50, 0.32, 0.23], [0.36, 0.21, 0.13], [0.20, 0.11, 0.065], [0.09, 0.05, 0.03]])


@dataclass(frozen=True)
class Appearance:
    """Everything about an image that is not geometry. Colours linear RGB 0..1."""

    light: Lighting
    skin_rgb: np.ndarray
    cloth_rgb: np.ndarray
    cloth_rgb2: np.ndarray
    cloth_stripe_m: float  # stripe period, 0 = plain
    background: str  # "studio", "wall", "clutter", "texture"
    background_rgb: np.ndarray
    background_rgb2: np.ndarray
    background_depth_m: float
    exposure: float  # linear gain before the camera curve
    white_balance: np.ndarray  # per-channel gain
    gamma: float
    blur_px: float  # optical blur sigma
    noise_dn: float  # sensor noise, digital numbers (0..255 scale)
    texture_seed: int

    @classmethod
    def sample(cls, rng: np.random.Generator, level: str = "full") -> Appearance:
        """A random appearance at the given randomisation level."""
        if level not in LEVELS:
            raise ValueError(f"unknown randomisation level {level!r}; allowed: {', '.join(LEVELS)}")
        a = {"none": 0.0, "mild": 0.35, "full": 1.0}[level]

        def direction(mean: tuple[float, float, float], spread: float) -> np.ndarray:
            d = np.asarray(mean) + rng.normal(0.0, spread * a, 3)
            return d / np.linalg.norm(d)

        temperature = rng.normal(0.0, 0.12 * a, 3)
        key = 2.0 * np.exp(rng.normal(0.0, 0.35 * a)) * (1.0 + temperature)
        skin_pos = 1.0 if a == 0 else rng.uniform(0.0, len(_SKIN) - 1.0) if a == 1.0 else rng.uniform(0.0, 2.0)
        i = int(min(skin_pos, len(_SKIN) - 2))
        skin = _SKIN[i] + (skin_pos - i) * (_SKIN[i + 1] - _SKIN[i])
        kinds = ("studio", "wall", "clutter", "texture")
        return cls(
            light=Lighting(
                key_dir=direction((-0.5, -0.6, -0.6), 0.6),
                key_rgb=np.clip(key, 0.2, 6.0),
                fill_dir=direction((0.7, -0.1, -0.7), 0.5),
                fill_rgb=np.full(3, 0.45) * np.exp(rng.normal(0.0, 0.5 * a)),
                ambient_rgb=np.full(3, 0.25) * np.exp(rng.normal(0.0, 0.5 * a)) * (1.0 + rng.normal(0, 0.1 * a, 3)),
            ),
            skin_rgb=np.clip(skin * (1.0 + rng.normal(0.0, 0.05 * a, 3)), 0.01, 1.0),
            cloth_rgb=_muted(rng.uniform(0.02, 0.8, 3), a) if a else np.array([0.15, 0.2, 0.35]),
            cloth_rgb2=_muted(rng.uniform(0.02, 0.8, 3), a),
            cloth_stripe_m=float(rng.choice([0.0, 0.0, 0.012, 0.03])) if a else 0.0,
            background=str(rng.choice(kinds if a == 1.0 else kinds[:2])) if a else "studio",
            background_rgb=_muted(rng.uniform(0.05, 0.9, 3), a) if a else np.full(3, 0.85),
            background_rgb2=_muted(rng.uniform(0.02, 0.9, 3), a),
            background_depth_m=float(rng.uniform(1.2, 3.5)) if a else 1.6,
            exposure=float(np.exp(rng.normal(0.0, 0.3 * a))),
            white_balance=1.0 + rng.normal(0.0, 0.06 * a, 3),
            gamma=float(2.2 * np.exp(rng.normal(0.0, 0.06 * a))),
            blur_px=float(rng.uniform(0.3, 0.3 + 1.0 * a)),
            noise_dn=float(rng.uniform(1.5, 1.5 + 4.0 * a)),
            texture_seed=int(rng.integers(2**31)),
        )


def _muted(rgb: np.ndarray, amount: float) -> np.ndarray:
    """Random colours are desaturated towards grey except at full randomisation (rooms are dull)."""
    return rgb.mean() + (rgb - rgb.mean()) * (0.25 + 0.75 * amount**2)


def background_image(app: Appearance, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """(H, W, 3) linear RGB float32 and (H, W) depth in metres of the scene behind the person."""
    rng = np.random.default_rng(app.texture_seed)
    ys = np.linspace(0.0, 1.0, height, dtype=np.float32)[:, None, None]
    c1, c2 = app.background_rgb.astype(np.float32), app.background_rgb2.astype(np.float32)
    img = np.broadcast_to(c1 * (1.05 - 0.15 * ys), (height, width, 3)).copy()
    depth = np.full((height, width), app.background_depth_m, np.float32)
    depth *= 1.0 + rng.uniform(-0.15, 0.15) * np.linspace(-1, 1, width, dtype=np.float32)[None, :]
    if app.background in ("wall", "clutter"):
        floor = int(height * rng.uniform(0.65, 0.95))
        img[floor:] = c2 * 0.6
        depth[floor:] *= np.linspace(1.0, 0.7, height - floor, dtype=np.float32)[:, None]
        for _ in range(rng.integers(2, 5) if app.background == "wall" else rng.integers(8, 20)):
            x0, y0 = int(rng.integers(0, width)), int(rng.integers(0, height))
            w, h = int(rng.integers(20, 250)), int(rng.integers(20, 250))
            cv2.rectangle(img, (x0, y0), (x0 + w, y0 + h), rng.uniform(0.02, 0.9, 3).tolist(), -1)
            cv2.rectangle(depth, (x0, y0), (x0 + w, y0 + h), float(app.background_depth_m * rng.uniform(0.6, 1.0)), -1)
    if app.background in ("texture", "clutter"):
        noise = cv2.resize(rng.uniform(0.0, 1.0, (height // 16, width // 16, 3)).astype(np.float32), (width, height))
        img *= 0.6 + 0.8 * noise
        fine = rng.uniform(0.85, 1.15, (height, width)).astype(np.float32)
        img *= cv2.GaussianBlur(fine, (0, 0), 1.0)[..., None]
    return np.clip(img, 0.0, 1.0), depth


def camera_response(linear: np.ndarray, app: Appearance) -> np.ndarray:
    """Linear RGB to the camera's output on a 0..1 scale: white balance, exposure, gamma."""
    gain = (app.exposure * app.white_balance).astype(np.float32)
    return np.clip(linear * gain, 0.0, 1.0) ** np.float32(1.0 / app.gamma)
