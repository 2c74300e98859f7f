"""Segmentation quality: intersection over union (IoU) and F1 (Dice) of binary hair masks.

Per image, IoU = |P & G| / |P | G| and F1 = 2 |P & G| / (|P| + |G|); both are 1 when prediction
and ground truth are both empty (nothing to find, nothing found). A data set's score is the mean
over its images, so every image counts the same whatever its amount of hair; this is how the
per-style tables are read.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MaskScore:
    iou: float
    f1: float


def mask_score(predicted: np.ndarray, truth: np.ndarray) -> MaskScore:
    """IoU and F1 of two bool masks of the same shape."""
    if predicted.shape != truth.shape:
        raise ValueError(f"mask shapes differ: {predicted.shape} vs {truth.shape}")
    intersection = int(np.count_nonzero(predicted & truth))
    union = int(np.count_nonzero(predicted | truth))
    total = int(np.count_nonzero(predicted)) + int(np.count_nonzero(truth))
    if union == 0:
        return MaskScore(iou=1.0, f1=1.0)
    return MaskScore(iou=intersection / union, f1=2.0 * intersection / total)


@dataclass(frozen=True)
class MeanScore:
    iou: float
    f1: float
    count: int


def mean_score(scores: Iterable[MaskScore]) -> MeanScore:
    """Mean IoU and F1 over images (NaN for none)."""
    values = np.array([(s.iou, s.f1) for s in scores], dtype=np.float64).reshape(-1, 2)
    if len(values) == 0:
        return MeanScore(iou=float("nan"), f1=float("nan"), count=0)
    iou, f1 = values.mean(axis=0)
    return MeanScore(iou=float(iou), f1=float(f1), count=len(values))


def grouped_scores(
    scores: Iterable[MaskScore], metas: Iterable[Mapping[str, str]], key: str
) -> dict[str, MeanScore]:
    """Mean scores per value of metadata `key` (e.g. "style"); images without the key are skipped."""
    groups: dict[str, list[MaskScore]] = defaultdict(list)
    for score, meta in zip(scores, metas, strict=True):
        if key in meta:
            groups[meta[key]].append(score)
    return {value: mean_score(group) for value, group in sorted(groups.items())}


def isolated_error(predicted: np.ndarray, truth: np.ndarray) -> float:
    """Share of the union |P | G| that is wrong at isolated true pixels: pixels whose true label
    disagrees with at least 5 of their 8 neighbours (a lone pixel of hair where strands thin out, a
    hole inside the hair). A smooth outline cannot match them; in the simulator they are where a
    strand covers half a pixel or not. 0 for empty masks."""
    union = int(np.count_nonzero(predicted | truth))
    if union == 0:
        return 0.0
    padded = np.pad(truth, 1, mode="edge").astype(np.uint8)
    height, width = truth.shape
    neighbours = sum(padded[1 + dy : 1 + dy + height, 1 + dx : 1 + dx + width]
                     for dy in (-1, 0, 1) for dx in (-1, 0, 1) if dy or dx)
    isolated = np.where(truth, neighbours <= 3, neighbours >= 5)
    return int(np.count_nonzero((predicted != truth) & isolated)) / union
