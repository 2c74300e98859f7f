"""Training-time augmentation of (image, mask) pairs, producing the network's input size.

Geometry first (one affine warp: scale the whole image, or a box of it around the hair
(hair_roi.py), to cover the output, random zoom, shift, horizontal flip; the image and its mask
move together), then colour on the small result, which is cheap:
brightness and contrast, saturation, hue (hair colour varies; hue shifts teach the network
that colour alone is not hair), Gaussian blur (Kinect v1 images are soft) and sensor noise.

Sizes are (width, height) in pixels; images uint8 RGB (H, W, 3), masks bool (H, W).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from services.segmenter.hair_roi import RoiBox

Size = tuple[int, int]  # (width, height)


@dataclass(frozen=True, kw_only=True)
class AugmentationConfig:
    """zoom_range: scale relative to covering the output (>1 zooms in). max_shift: fraction of the
    output size. brightness: +/- fraction of full scale. contrast, saturation: +/- relative.
    hue_shift_deg: +/- degrees. blur_sigma_px: largest Gaussian sigma, output pixels.
    noise_std: largest Gaussian noise std, grey levels."""

    flip_probability: float = 0.5
    zoom_range: tuple[float, float] = (0.8, 1.3)
    max_shift: float = 0.1
    brightness: float = 0.2
    contrast: float = 0.25
    saturation: float = 0.35
    hue_shift_deg: float = 12.0
    blur_probability: float = 0.3
    blur_sigma_px: float = 1.2
    noise_probability: float = 0.5
    noise_std: float = 6.0

    def __post_init__(self) -> None:
        low, high = self.zoom_range
        if not 0.0 < low <= high:
            raise ValueError(f"zoom_range must be 0 < low <= high, got {self.zoom_range}")
        for name in ("flip_probability", "blur_probability", "noise_probability"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)}")


def fit_to_input(
    rgb: np.ndarray, mask: np.ndarray, size: Size, box: RoiBox | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Deterministic: the whole image, or its `box`, resized to `size` (as at inference), mask likewise."""
    box = box or RoiBox.whole(rgb.shape)
    image = cv2.resize(rgb[box.slices], size, interpolation=cv2.INTER_AREA)
    labels = cv2.resize(mask[box.slices].astype(np.uint8), size, interpolation=cv2.INTER_NEAREST)
    return image, labels.astype(bool)


def _geometry(box: RoiBox, size: Size, rng: np.random.Generator, config: AugmentationConfig) -> np.ndarray:
    """2x3 affine map from input pixels to output pixels."""
    out_w, out_h = size
    scale = max(out_w / box.width, out_h / box.height) * rng.uniform(*config.zoom_range)
    shift = rng.uniform(-config.max_shift, config.max_shift, size=2) * np.array([out_w, out_h])
    sign = -1.0 if rng.random() < config.flip_probability else 1.0
    # Centre of the box onto the centre of the output (pixel centres: (n - 1) / 2), then shift.
    centre_in = np.array([box.x + (box.width - 1) / 2, box.y + (box.height - 1) / 2])
    centre_out = np.array([(out_w - 1) / 2, (out_h - 1) / 2]) + shift
    linear = np.diag([sign * scale, scale])
    return np.hstack([linear, (centre_out - linear @ centre_in)[:, None]])


def _colour(image: np.ndarray, rng: np.random.Generator, config: AugmentationConfig, detail: int = 1) -> np.ndarray:
    hsv = cv2.cvtColor(image, cv2.COLOR_RGB2HSV)
    hue_shift = rng.uniform(-config.hue_shift_deg, config.hue_shift_deg) / 2.0  # OpenCV: 2 deg/unit
    hsv[..., 0] = ((hsv[..., 0].astype(np.float32) + hue_shift) % 180.0).astype(np.uint8)
    saturation = 1.0 + rng.uniform(-config.saturation, config.saturation)
    hsv[..., 1] = np.clip(hsv[..., 1].astype(np.float32) * saturation, 0, 255).astype(np.uint8)
    out = cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB).astype(np.float32)
    contrast = 1.0 + rng.uniform(-config.contrast, config.contrast)
    brightness = 255.0 * rng.uniform(-config.brightness, config.brightness)
    out = (out - out.mean()) * contrast + out.mean() + brightness
    if rng.random() < config.blur_probability:
        out = cv2.GaussianBlur(out, (0, 0), detail * rng.uniform(0.3, config.blur_sigma_px))
    if rng.random() < config.noise_probability:
        out += rng.normal(0.0, rng.uniform(0.0, config.noise_std), size=out.shape).astype(np.float32)
    return np.clip(out, 0, 255).astype(np.uint8)


def augment(
    rgb: np.ndarray,
    mask: np.ndarray,
    size: Size,
    rng: np.random.Generator,
    config: AugmentationConfig,
    box: RoiBox | None = None,
    detail: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """A random variant of (rgb, mask), or of its `box`, at `size`; the mask stays aligned with the
    image. detail: the same variant at `detail` x `size` (its blur scaled to match), for a loss at
    a finer resolution than the network's (training.py)."""
    size = (size[0] * detail, size[1] * detail)
    affine = _geometry(box or RoiBox.whole(rgb.shape), size, rng, config)
    # Reflecting at the border keeps zoomed-out images free of black frames the network could learn.
    image = cv2.warpAffine(rgb, affine, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT_101)
    labels = cv2.warpAffine(
        mask.astype(np.uint8), affine, size, flags=cv2.INTER_NEAREST, borderMode=cv2.BORDER_REFLECT_101
    )
    return _colour(image, rng, config, detail), labels.astype(bool)
