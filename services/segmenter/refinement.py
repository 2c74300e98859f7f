"""Spatial refinement of the hair mask at full resolution (the paper's Sec. "Refining the segmented
region"), given the network's probability, the colour image and the registered depth image.

1. Threshold the probability and keep the largest connected component (8-connected): drops
   false positives such as other people or hair-coloured objects elsewhere in the frame. Beyond
   the paper, components at least `min_component_share` of the largest's area are kept too: hair
   that the face or the neck parts in two (front views of long hair) is two large pieces.
2. Median hair depth over that component, and a spread sigma. The paper says "two standard
   deviations"; sigma is estimated as 1.4826 x MAD (equal to the standard deviation for normally
   distributed depths), so background pixels wrongly inside the mask do not widen the band.
   A floor (`min_depth_sigma_m`) keeps the band wider than the sensor's noise.
3. Hue range: the smallest circular arc of hue that holds `hue_coverage` of the component's
   pixels (hue wraps at red, where brown and auburn hair sit, so a plain min..max would fail).
4. Pixels within `depth_sigmas` sigma of the median depth AND inside the hue arc are added back,
   but only near the component (within a square of side 2 `grow_radius_px` + 1 around each of its
   pixels; a square because its dilation is separable and 20x faster than a disc's): the face and
   shoulders share the hair's depth and often its hue, and the paper's rule alone would swallow
   them. And only where the network's probability is at least `addback_min_probability` (0:
   the paper's rule): without that floor the add-back took in so much face, neck and clothing
   that it lowered the held-out IoU. With the guided upsampling's sharper probability a floor
   of 0.5 scored best (the add-back then restores small hair pieces near the kept ones); the
   model card has the figures.

Without depth only step 1 runs. Depth is uint16 in the sensor's units (0 = no depth), colour is
uint8 RGB; both (H, W) aligned pixel for pixel.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from common.hair_plane import MAD_TO_SIGMA

HUE_BINS = 180  # OpenCV's 8-bit hue: 0..179, 2 degrees per unit
MAX_DEPTH_SAMPLES = 5_000  # the median of a strided subsample is as good and much cheaper


@dataclass(frozen=True, kw_only=True)
class RefinementConfig:
    """threshold: probability above which a pixel is hair. depth_sigmas: half-width of the depth
    band in sigmas (paper: 2). min_depth_sigma_m: floor on sigma, metres. hue_coverage: fraction
    of the component's hues the hue arc holds. grow_radius_px: how far (pixels, full resolution)
    from the component pixels may be added. min_depth_pixels: fewer valid depths skip the add-back.
    addback_min_probability: the network's least probability for a pixel to be added back.
    min_component_share: components with at least this share of the largest's area are kept."""

    threshold: float = 0.5
    depth_sigmas: float = 2.0
    min_depth_sigma_m: float = 0.01
    hue_coverage: float = 0.9
    grow_radius_px: int = 24
    min_depth_pixels: int = 50
    addback_min_probability: float = 0.5
    min_component_share: float = 0.2

    def __post_init__(self) -> None:
        if not 0.0 < self.min_component_share <= 1.0:
            raise ValueError(f"min_component_share must be in (0, 1], got {self.min_component_share}")
        if not 0.0 <= self.addback_min_probability <= 1.0:
            raise ValueError(f"addback_min_probability must be in [0, 1], got {self.addback_min_probability}")
        if not 0.0 < self.threshold < 1.0:
            raise ValueError(f"threshold must be in (0, 1), got {self.threshold}")
        if not 0.0 < self.hue_coverage <= 1.0:
            raise ValueError(f"hue_coverage must be in (0, 1], got {self.hue_coverage}")
        if self.depth_sigmas <= 0.0 or self.min_depth_sigma_m < 0.0 or self.grow_radius_px < 0:
            raise ValueError("depth_sigmas must be positive; min_depth_sigma_m, grow_radius_px >= 0")


Box = tuple[int, int, int, int]  # x, y, width, height in pixels


def largest_components(mask: np.ndarray, min_share: float = 1.0) -> tuple[np.ndarray, Box | None]:
    """The 8-connected components of a bool mask with at least `min_share` of the largest one's
    area (1: the largest alone), and their bounding box (None if empty)."""
    mask = np.ascontiguousarray(mask, dtype=bool).view(np.uint8)
    # Labelled within the mask's bounding box only: the hair is a part of the frame, and labelling
    # and reading back the whole frame took 4x as long (4.0 against 0.7 ms on the val split).
    bx, by, bw, bh = cv2.boundingRect(mask)
    if bw == 0:
        return np.zeros(mask.shape, dtype=bool), None
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask[by : by + bh, bx : bx + bw], connectivity=8)
    areas = stats[1:, cv2.CC_STAT_AREA]
    kept = 1 + np.flatnonzero(areas >= min_share * areas.max())
    x0, y0 = stats[kept, cv2.CC_STAT_LEFT].min(), stats[kept, cv2.CC_STAT_TOP].min()
    x1 = (stats[kept, cv2.CC_STAT_LEFT] + stats[kept, cv2.CC_STAT_WIDTH]).max()
    y1 = (stats[kept, cv2.CC_STAT_TOP] + stats[kept, cv2.CC_STAT_HEIGHT]).max()
    components = np.zeros(mask.shape, dtype=bool)
    if len(kept) == 1:  # the usual case: a comparison (0.01 ms over a 400x300 box) beats a lookup (0.27)
        components[by : by + bh, bx : bx + bw] = labels == kept[0]
    else:
        table = np.zeros(count, dtype=bool)
        table[kept] = True
        components[by : by + bh, bx : bx + bw] = table[labels]
    return components, (int(bx + x0), int(by + y0), int(x1 - x0), int(y1 - y0))


def hue_arc(hues: np.ndarray, coverage: float) -> np.ndarray:
    """Bool lookup table over the 180 OpenCV hues: True on the smallest circular arc that holds
    at least `coverage` of `hues` (uint8 values in 0..179)."""
    hist = np.bincount(hues.ravel(), minlength=HUE_BINS)[:HUE_BINS]
    cumulative = np.concatenate([[0], np.cumsum(np.tile(hist, 2))])
    starts = np.arange(HUE_BINS)
    lengths = np.arange(1, HUE_BINS + 1)
    # mass[l, s]: how many hues fall in the arc of length l + 1 starting at bin s (wrapping).
    mass = cumulative[starts[None, :] + lengths[:, None]] - cumulative[starts[None, :]]
    length_index = int(np.argmax((mass >= coverage * hist.sum()).any(axis=1)))
    start = int(np.argmax(mass[length_index]))
    table = np.zeros(HUE_BINS, dtype=bool)
    table[(start + np.arange(length_index + 1)) % HUE_BINS] = True
    return table


def depth_band(depths: np.ndarray, sigmas: float, min_sigma: float) -> tuple[float, float]:
    """(low, high) = median -/+ sigmas x max(1.4826 MAD, min_sigma), in the units of `depths`."""
    sample = depths[:: max(1, depths.size // MAX_DEPTH_SAMPLES)].astype(np.float32)
    median = float(np.median(sample))
    sigma = max(MAD_TO_SIGMA * float(np.median(np.abs(sample - median))), min_sigma)
    return median - sigmas * sigma, median + sigmas * sigma


def refine_mask(
    probability: np.ndarray,
    rgb: np.ndarray,
    depth: np.ndarray | None,
    depth_scale: float,
    config: RefinementConfig = RefinementConfig(),
) -> np.ndarray:
    """Refined bool hair mask (H, W). probability: float (H, W) in [0, 1]; rgb: uint8 (H, W, 3);
    depth: uint16 (H, W) or None; depth_scale: metres per depth unit (Kinect: 0.001)."""
    component, box = largest_components(probability >= config.threshold, config.min_component_share)
    if depth is None or box is None:
        return component
    # Everything below happens inside the component's box grown by the radius: cheaper, and
    # nothing outside it could be added anyway.
    r = config.grow_radius_px
    height, width = component.shape
    x, y, w, h = box
    roi = (slice(max(y - r, 0), min(y + h + r, height)), slice(max(x - r, 0), min(x + w + r, width)))
    local = component[roi]
    local_depth = depth[roi]
    hair_depths = local_depth[local & (local_depth > 0)]
    if hair_depths.size < config.min_depth_pixels:
        return component
    low, high = depth_band(hair_depths, config.depth_sigmas, config.min_depth_sigma_m / depth_scale)
    hue = cv2.cvtColor(np.ascontiguousarray(rgb[roi]), cv2.COLOR_RGB2HSV)[..., 0]
    table = np.zeros(256, dtype=np.uint8)  # cv2.LUT wants 256 entries; 6x faster than indexing
    table[:HUE_BINS] = hue_arc(hue[local], config.hue_coverage)
    in_hue = cv2.LUT(hue, table).view(bool)
    near = cv2.dilate(local.astype(np.uint8), np.ones((2 * r + 1, 2 * r + 1), np.uint8)).view(bool)
    in_depth = (local_depth > 0) & (local_depth >= low) & (local_depth <= high)
    refined = component.copy()
    refined[roi] |= near & in_depth & in_hue & (probability[roi] >= config.addback_min_probability)
    return refined
