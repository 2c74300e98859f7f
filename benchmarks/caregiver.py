"""A simulated caregiver correcting a hair mask with the Teach mode's brushes, knowing the true hair:
each stroke goes through the largest region the mask has wrong (missed hair: the add brush; marked
background: the remove brush), along its middle, with a brush as wide as the region is.

The page's brush is a disk dragged along a polyline (static/teach.js); `paint` draws the same, so a
stroke planned here does to the mask here what it does on the page. Used by the Teach benchmark
(benchmarks/teach_person.py: the masks it teaches are what this caregiver makes) and by the
browser test, which draws the strokes with the mouse.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from training.metrics import mask_score

MIN_RADIUS, MAX_RADIUS = 3, 40
SPECK_PX = 5  # wrong regions thinner than this are left: no caregiver paints single strands
MIN_AREA_PX = 100  # nor ones smaller than a small dab


@dataclass(frozen=True)
class Stroke:
    add: bool
    radius: float
    points: tuple[tuple[float, float], ...]  # (x, y) pixels


def paint(mask: np.ndarray, stroke: Stroke) -> np.ndarray:
    """The mask after the stroke: disks of `radius` along the polyline set (add) or cleared."""
    ink = np.zeros(mask.shape, np.uint8)
    pts = np.round(np.asarray(stroke.points)).astype(np.int32)
    r = int(round(stroke.radius))
    for p in pts:
        cv2.circle(ink, (int(p[0]), int(p[1])), r, 1, -1)
    if len(pts) > 1:
        cv2.polylines(ink, [pts.reshape(-1, 1, 2)], False, 1, thickness=2 * r + 1)
    out = mask.copy()
    out[ink > 0] = stroke.add
    return out


def wrong_regions(mask: np.ndarray, truth: np.ndarray) -> list[tuple[bool, np.ndarray]]:
    """(add?, region) of what the mask has wrong, largest first; specks and strands left out."""
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (SPECK_PX, SPECK_PX))
    out = []
    for add, wrong in ((True, truth & ~mask), (False, mask & ~truth)):
        opened = cv2.morphologyEx(wrong.astype(np.uint8), cv2.MORPH_OPEN, kernel)
        count, labels, stats, _ = cv2.connectedComponentsWithStats(opened, connectivity=8)
        out += [(add, labels == i) for i in range(1, count) if stats[i, cv2.CC_STAT_AREA] >= MIN_AREA_PX]
    return sorted(out, key=lambda r: -int(r[1].sum()))


def plan_stroke(add: bool, region: np.ndarray) -> Stroke:
    """One stroke along the middle of `region`: ridge points of its distance transform in slices
    along its long axis, the brush as wide as the region's thickest part (within the brush sizes)."""
    dist = cv2.distanceTransform(region.astype(np.uint8), cv2.DIST_L2, 5)
    radius = float(np.clip(dist.max(), MIN_RADIUS, MAX_RADIUS))
    ys, xs = np.nonzero(region)
    pts = np.stack([xs, ys], 1).astype(np.float64)
    centre = pts.mean(0)
    axis = np.linalg.svd(pts - centre, full_matrices=False)[2][0]
    along = (pts - centre) @ axis
    step = max(radius, 4.0)
    points = []
    for lo in np.arange(along.min(), along.max() + 1e-9, step):
        inside = (along >= lo) & (along < lo + step)
        if inside.any():
            k = np.argmax(dist[ys[inside], xs[inside]])
            points.append((float(xs[inside][k]), float(ys[inside][k])))
    return Stroke(add, radius, tuple(points))


def next_stroke(mask: np.ndarray, truth: np.ndarray) -> Stroke | None:
    """The stroke that fixes the most, or None when nothing a brush could fix is left."""
    best, best_gain = None, 0
    for add, region in wrong_regions(mask, truth)[:4]:
        stroke = plan_stroke(add, region)
        after = paint(mask, stroke)
        gain = int((mask != truth).sum()) - int((after != truth).sum())
        if gain > best_gain:
            best, best_gain = stroke, gain
    return best


def iou(mask: np.ndarray, truth: np.ndarray) -> float:
    return mask_score(mask, truth).iou


def correct(mask: np.ndarray, truth: np.ndarray, max_strokes: int = 10, target_iou: float = 0.95) -> tuple[np.ndarray, list[Stroke]]:
    """Strokes until the mask reaches `target_iou` against the truth, nothing is left to fix, or
    `max_strokes` are spent; the mask and the strokes."""
    strokes: list[Stroke] = []
    while len(strokes) < max_strokes and iou(mask, truth) < target_iou:
        stroke = next_stroke(mask, truth)
        if stroke is None:
            break
        mask = paint(mask, stroke)
        strokes.append(stroke)
    return mask, strokes
