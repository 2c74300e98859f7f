"""The Teach mode's one-click suggestion: the mask on show snapped to the image's colour edges and
to the depth (GrabCut, OpenCV's graph cut with colour mixtures), seeded from what is known.

- Where the caregiver painted (the mask differs from the network's at capture), the middle of
  each painted region is what they said; only its edge, `band_px` wide, is left to GrabCut, so a
  rough, wide stroke is trimmed to the hair's outline.
- Elsewhere the network's probability seeds it: over `sure` (and in the mask) is hair, under
  `unlikely` is not, the rest GrabCut decides from the colours of the sure parts. On the
  simulator's frames this left the network's own mask about as good as it was (mean IoU 0.911 ->
  0.915 on 15 frames: 5 of the Teach benchmark's held-out person, 10 of the held-out test split;
  -0.017 to +0.041 frame by frame), where seeding from the thresholded mask alone cost 0.02-0.03.
- Where the depth says a pixel lies more than `behind_m` behind the hair (the wall, the chair's
  back) it is not hair whatever its colour: dark hair against a dark wall is where colour fails.
- Only the parts connected to sure hair are kept: a hair-coloured patch of background never
  appears out of nowhere.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class SuggestionSettings:
    band_px: int = 6  # a painted region's edge left to GrabCut, pixels
    sure: float = 0.7  # network probability: hair, where the mask has hair
    unlikely: float = 0.2  # network probability: not hair
    behind_m: float = 0.3  # this far behind the hair's median depth is background
    margin_px: int = 40  # the box GrabCut works in: the mask's, grown by this
    iterations: int = 3


def suggest_mask(rgb: np.ndarray, depth_mm: np.ndarray | None, mask: np.ndarray, probability: np.ndarray,
                 network_mask: np.ndarray, settings: SuggestionSettings = SuggestionSettings()) -> np.ndarray:
    """(H, W) bool: `mask` snapped to rgb (H, W, 3) uint8 and the depth (mm, 0 = none; None: colour
    only), given the network's probability (H, W) in 0..1 and its mask at capture. An empty mask
    is returned as it is: there is nothing to snap."""
    mask, network_mask = mask.astype(bool), network_mask.astype(bool)
    if not mask.any():
        return mask
    s = settings
    h, w = mask.shape
    ys, xs = np.nonzero(mask | network_mask)
    y0, y1 = max(0, ys.min() - s.margin_px), min(h, ys.max() + s.margin_px + 1)
    x0, x1 = max(0, xs.min() - s.margin_px), min(w, xs.max() + s.margin_px + 1)
    m, p = mask[y0:y1, x0:x1], probability[y0:y1, x0:x1]
    labels = np.full(m.shape, cv2.GC_PR_BGD, np.uint8)
    labels[p < s.unlikely] = cv2.GC_BGD
    labels[m] = cv2.GC_PR_FGD
    labels[m & (p > s.sure)] = cv2.GC_FGD
    disk = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * s.band_px + 1, 2 * s.band_px + 1))
    added = (m & ~network_mask[y0:y1, x0:x1]).astype(np.uint8)
    removed = (~m & network_mask[y0:y1, x0:x1]).astype(np.uint8)
    labels[cv2.erode(added, disk) > 0] = cv2.GC_FGD
    labels[(added > 0) & (labels == cv2.GC_BGD)] = cv2.GC_PR_FGD  # painted over "unlikely": the caregiver knows
    labels[cv2.erode(removed, disk) > 0] = cv2.GC_BGD
    labels[(removed > 0) & (labels == cv2.GC_FGD)] = cv2.GC_PR_BGD
    if depth_mm is not None:
        d = depth_mm[y0:y1, x0:x1].astype(np.float64)
        hair_depth = d[m & (d > 0)]
        if len(hair_depth):
            labels[(d > 0) & (d > np.median(hair_depth) + 1000.0 * s.behind_m)] = cv2.GC_BGD
    sure = labels == cv2.GC_FGD
    if not sure.any() or not np.any(labels == cv2.GC_BGD) and not np.any(labels == cv2.GC_PR_BGD):
        return mask
    bgd, fgd = np.zeros((1, 65)), np.zeros((1, 65))
    try:
        cv2.grabCut(np.ascontiguousarray(rgb[y0:y1, x0:x1, ::-1]), labels, None, bgd, fgd, s.iterations, cv2.GC_INIT_WITH_MASK)
    except cv2.error:  # too few pixels of one kind to model: the mask stands
        return mask
    hair = (labels == cv2.GC_FGD) | (labels == cv2.GC_PR_FGD)
    _, parts = cv2.connectedComponents(hair.astype(np.uint8), connectivity=8)
    keep = np.isin(parts, np.unique(parts[sure & hair]))
    keep &= parts > 0
    out = np.zeros_like(mask)
    out[y0:y1, x0:x1] = keep
    return out
