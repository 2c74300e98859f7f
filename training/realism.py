"""Training-time realism for simulated frames: what the network must not learn from the simulator.

On real photographs the network trained on the plain simulator marked 100 % of a face and a third
of everything else (a space suit, a studio backdrop, a rocket) as hair: it had learnt that hair is
whatever is textured and not a plain cartoon skin or a plain room. Each simulated sample, before
the usual augmentation (augmentation.py), is varied where the simulator knows its parts
(`Sample.parts`, from `hairbot sim dataset`: the person by depth, the face, the clothes):

- the room behind the person becomes a real photograph without people or a procedural texture
  (training/photo_textures.py), sometimes defocused;
- the clothes take a texture, shaded by the simulated cloth's own light;
- the face (and the neck and ears) gets the fine detail and uneven shading of real skin (a photograph's high frequencies
  and a smooth field, multiplied in), so a textured face is not hair either;
- some samples are no person at all: a texture with an empty mask (fur, grass, gravel, fabric, text:
  the hard negatives);
- colour shortcuts are broken further: greyscale and JPEG artefacts.

Images uint8 RGB (H, W, 3); masks bool (H, W).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import cv2
import numpy as np

from training.photo_textures import texture


@dataclass(frozen=True, kw_only=True)
class RealismConfig:
    background: float = 0.7  # chance a sample's room becomes a texture
    clothes: float = 0.6
    skin: float = 0.6
    negative: float = 0.12  # share of samples replaced by a texture without hair
    greyscale: float = 0.1
    jpeg: float = 0.3

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"RealismConfig.{name} must be in [0, 1], got {value}")

    def scaled(self, factor: float) -> RealismConfig:
        """Every chance times `factor` (at most 1)."""
        return RealismConfig(**{name: min(1.0, value * factor) for name, value in vars(self).items()})


def _feather(mask: np.ndarray, sigma: float = 1.0) -> np.ndarray:
    """mask as float32 (H, W, 1) weights with a soft edge."""
    return cv2.GaussianBlur(mask.astype(np.float32), (0, 0), sigma)[..., None]


def _luminance(rgb: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY).astype(np.float32)


def replace_background(rgb: np.ndarray, person: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The pixels off the person replaced by a texture, defocused half the time."""
    h, w = person.shape
    back = texture((w, h), rng).astype(np.float32)
    if rng.random() < 0.5:
        back = cv2.GaussianBlur(back, (0, 0), rng.uniform(0.5, 4.0))
    keep = _feather(person)
    return (keep * rgb + (1.0 - keep) * back).clip(0, 255).astype(np.uint8)


def retexture(rgb: np.ndarray, region: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The pixels of `region` (the clothes) coloured by a texture, keeping the region's shading."""
    if not region.any():
        return rgb
    h, w = region.shape
    shade = _luminance(rgb)
    shade = shade / max(float(np.median(shade[region])), 1.0)
    cloth = texture((w, h), rng).astype(np.float32) * shade[..., None]
    keep = _feather(region)
    return (keep * cloth + (1.0 - keep) * rgb).clip(0, 255).astype(np.uint8)


def skin_detail(rgb: np.ndarray, region: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The pixels of `region` (the face) with a photograph's fine detail and a smooth shading
    field multiplied in: pores, wrinkles, freckles and uneven light, as real skin has."""
    if not region.any():
        return rgb
    h, w = region.shape
    grey = _luminance(texture((w, h), rng, photo_share=1.0))
    detail = grey - cv2.GaussianBlur(grey, (0, 0), rng.uniform(1.5, 4.0))
    detail /= max(float(detail.std()), 1.0)
    field = cv2.resize(rng.normal(0.0, 1.0, (4, 4)).astype(np.float32), (w, h), interpolation=cv2.INTER_CUBIC)
    gain = 1.0 + rng.uniform(0.03, 0.12) * detail + rng.uniform(0.0, 0.15) * field
    weight = _feather(region)[..., 0]
    factor = 1.0 + weight * (gain - 1.0)
    return (rgb.astype(np.float32) * factor[..., None]).clip(0, 255).astype(np.uint8)


def negative(shape: tuple[int, int], rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A sample without hair: a texture of `shape` (H, W) and an empty mask."""
    h, w = shape
    return texture((w, h), rng), np.zeros((h, w), bool)


def finish(rgb: np.ndarray, rng: np.random.Generator, config: RealismConfig) -> np.ndarray:
    """The colour shortcuts broken after the usual augmentation: greyscale, JPEG artefacts."""
    if rng.random() < config.greyscale:
        rgb = np.repeat(_luminance(rgb).astype(np.uint8)[..., None], 3, axis=2)
    if rng.random() < config.jpeg:
        ok, data = cv2.imencode(".jpg", rgb[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, int(rng.integers(25, 90))])
        if ok:
            rgb = np.ascontiguousarray(cv2.imdecode(data, cv2.IMREAD_COLOR)[..., ::-1])
    return rgb


def realistic(rgb: np.ndarray, mask: np.ndarray, parts: Mapping[str, np.ndarray], rng: np.random.Generator,
              config: RealismConfig) -> tuple[np.ndarray, np.ndarray]:
    """A more realistic variant of a sample before its augmentation; (rgb, mask), the mask
    unchanged unless the sample became a negative."""
    if rng.random() < config.negative:
        return negative(mask.shape, rng)
    if "person" in parts and rng.random() < config.background:
        rgb = replace_background(rgb, parts["person"] | mask, rng)
    if "clothes" in parts and rng.random() < config.clothes:
        rgb = retexture(rgb, parts["clothes"] & ~mask, rng)
    if "face" in parts and rng.random() < config.skin:  # the face, and with the person known the neck and ears
        skin = parts["face"] | (parts["person"] & ~parts["clothes"]) if {"person", "clothes"} <= parts.keys() else parts["face"]
        rgb = skin_detail(rgb, skin & ~mask, rng)
    return rgb, mask
