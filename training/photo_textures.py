"""Real photographs without people, and procedural textures: the backgrounds, clothes, skin
detail and hard negatives that make the simulated frames less unlike a real camera's.

The photographs are the ones scikit-image ships (its data folder, read from disk: nothing is
downloaded). Photographs of people that ship inside installed packages are this project's only
real evaluation material, so they are never read here: `PEOPLE` lists those known (scikit-image's
astronaut and cameraman and its Labeled Faces in the Wild subset; matplotlib's Grace Hopper is
not among scikit-image's files), and only the names in `PEOPLE_FREE` are opened.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import cv2
import numpy as np

# scikit-image's data files with no person in them: brick, fur, grass, gravel, coffee, coins,
# the moon, a page, text, a rocket launch, cells, a retina, a horse's silhouette, a motorcycle...
PEOPLE_FREE = (
    "brick.png", "cell.png", "chelsea.png", "chessboard_RGB.png", "clock_motion.png", "coffee.png", "coins.png",
    "color.png", "grass.png", "gravel.png", "horse.png", "hubble_deep_field.jpg", "ihc.png", "logo.png",
    "microaneurysms.png", "moon.png", "motorcycle_left.png", "motorcycle_right.png", "page.png", "phantom.png",
    "retina.jpg", "rocket.jpg", "text.png",
)
PEOPLE = ("astronaut.png", "camera.png", "lfw_subset.npy", "grace_hopper.jpg")


def skimage_data_folder() -> Path:
    try:
        import skimage
    except ImportError:
        raise RuntimeError("the real textures are scikit-image's photographs: pip install scikit-image") from None
    return Path(skimage.__file__).parent / "data"


@lru_cache(maxsize=1)
def photographs() -> tuple[np.ndarray, ...]:
    """The people-free photographs, uint8 RGB (H, W, 3) each (grey ones as three equal channels)."""
    folder, out = skimage_data_folder(), []
    for name in PEOPLE_FREE:
        image = cv2.imread(str(folder / name), cv2.IMREAD_COLOR)
        if image is not None and min(image.shape[:2]) >= 64:
            out.append(np.ascontiguousarray(cv2.cvtColor(image, cv2.COLOR_BGR2RGB)))
    if not out:
        raise RuntimeError(f"no texture photographs found in {folder}")
    return tuple(out)


def procedural(size: tuple[int, int], rng: np.random.Generator) -> np.ndarray:
    """A random texture (h, w, 3) uint8 of `size` (w, h): stripes, checks, smooth noise of a few
    octaves, or gradients, in random colours."""
    w, h = size
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
    kind = rng.integers(4)
    if kind == 0:  # stripes at a random angle and period (flags, shirts, blinds)
        angle, period = rng.uniform(0, np.pi), rng.uniform(6, 60)
        t = (np.cos(angle) * xs + np.sin(angle) * ys) / period
        value = (np.sin(2 * np.pi * t) > rng.uniform(-0.5, 0.5)).astype(np.float32)
    elif kind == 1:  # checks
        period = rng.uniform(8, 50)
        value = ((xs // period + ys // period) % 2).astype(np.float32)
    elif kind == 2:  # smooth noise: a few octaves, upsampled
        value = np.zeros((h, w), np.float32)
        for octave in range(1, 5):
            cells = (max(2, w // (64 // octave)), max(2, h // (64 // octave)))
            coarse = rng.random((cells[1], cells[0])).astype(np.float32)
            value += cv2.resize(coarse, (w, h), interpolation=cv2.INTER_CUBIC) / octave
    else:  # a gradient
        angle = rng.uniform(0, 2 * np.pi)
        value = np.cos(angle) * xs / w + np.sin(angle) * ys / h
    value = (value - value.min()) / max(float(np.ptp(value)), 1e-6)
    a, b = rng.integers(0, 256, 3), rng.integers(0, 256, 3)
    return (a + value[..., None] * (b - a)).clip(0, 255).astype(np.uint8)


def texture(size: tuple[int, int], rng: np.random.Generator, photo_share: float = 0.7) -> np.ndarray:
    """A random texture (h, w, 3) uint8 of `size` (w, h): mostly a crop of a people-free
    photograph at a random scale, flipped and turned, else a procedural one."""
    w, h = size
    if rng.random() >= photo_share:
        return procedural(size, rng)
    photo = photographs()[rng.integers(len(photographs()))]
    scale = max(w / photo.shape[1], h / photo.shape[0]) * rng.uniform(1.0, 3.0)
    big = cv2.resize(photo, (max(w, round(photo.shape[1] * scale)), max(h, round(photo.shape[0] * scale))),
                     interpolation=cv2.INTER_LINEAR)
    y, x = rng.integers(0, big.shape[0] - h + 1), rng.integers(0, big.shape[1] - w + 1)
    crop = big[y:y + h, x:x + w]
    if rng.random() < 0.5:
        crop = crop[:, ::-1]
    return np.ascontiguousarray(crop)
