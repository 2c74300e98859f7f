"""hair_neatness on drawn textures: parallel strands score near 1, strands every way near 0, in between in order."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from services.planner.hair_neatness import hair_neatness
from services.planner.structure_tensor import find_orientations

H, W = 240, 320


def strands(disorder_rad: float, seed: int = 0, count: int = 900) -> np.ndarray:
    """Short dark strokes on a light ground, at 30 degrees plus a random turn of up to +-disorder_rad."""
    rng = np.random.default_rng(seed)
    img = np.full((H, W), 200, np.uint8)
    for _ in range(count):
        x, y = rng.uniform(0, W), rng.uniform(0, H)
        angle = np.radians(30) + rng.uniform(-disorder_rad, disorder_rad)
        dx, dy = 12 * np.cos(angle), 12 * np.sin(angle)
        cv2.line(img, (int(x - dx), int(y - dy)), (int(x + dx), int(y + dy)), 60, 1, cv2.LINE_AA)
    return img


def score(img: np.ndarray, hair: np.ndarray | None = None) -> float:
    hair = np.ones(img.shape, bool) if hair is None else hair
    return hair_neatness(find_orientations(img, workers=1), hair).score


def test_parallel_strands_are_neat_and_strands_every_way_are_not():
    assert score(strands(0.0)) > 0.85
    assert score(strands(np.pi / 2)) < 0.45  # a few strands per cell: random ones still agree a little


def test_the_score_falls_as_the_strands_turn_more_every_way():
    scores = [score(strands(d)) for d in (0.0, 0.4, 0.8, 1.2, np.pi / 2)]
    assert scores == sorted(scores, reverse=True), scores


def test_only_hair_counts_and_the_least_neat_cell_is_found():
    img = strands(0.0)
    messy = strands(np.pi / 2, seed=1)
    img[:, W // 2:] = messy[:, W // 2:]  # the right half tangled
    neat = hair_neatness(find_orientations(img, workers=1), np.ones(img.shape, bool))
    x, _ = neat.least_neat()
    assert x > W // 2
    left_only = np.zeros(img.shape, bool)
    left_only[:, : W // 2] = True
    assert score(img, left_only) > 0.85 > score(img)
    assert np.isnan(hair_neatness(find_orientations(img, workers=1), np.zeros(img.shape, bool)).score)


def test_a_mask_of_another_shape_is_refused():
    with pytest.raises(ValueError, match="differ in shape"):
        hair_neatness(find_orientations(strands(0.0), workers=1), np.ones((10, 10), bool))
