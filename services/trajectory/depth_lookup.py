"""From path pixels to depths: a robust depth lookup, and smoothing of the 3D points along the path.

Depth is uint16 millimetres, 0 = no depth (the Kinect leaves holes at hair edges and shiny
strands). Each path pixel takes the median of the valid depths in a small window around it (the
Kinect's depth steps are ~2 mm at 0.8 m, and a median rejects the odd outlier); where that window
has no valid depth the window grows, up to `max_hole_radius_px`, so holes are filled from their
nearest neighbours. A pixel with no depth within that radius is an error, never a guess.
"""

from __future__ import annotations

import numpy as np


class MissingDepthError(ValueError):
    """Some path pixels have no valid depth within the search radius."""

    def __init__(self, indices: np.ndarray, radius_px: int):
        self.indices = np.asarray(indices)
        super().__init__(
            f"no depth within {radius_px} px of path points {self.indices.tolist()}; "
            "pick a start point on hair the camera sees"
        )


def lookup_depth(
    depth_mm: np.ndarray, pixels: np.ndarray, window_radius_px: int = 1, max_hole_radius_px: int = 8
) -> tuple[np.ndarray, np.ndarray]:
    """Depth in metres (N,) at pixels (N, 2) (x right, y down), and (N,) bool: filled from farther away.

    The first window is (2 * window_radius_px + 1)^2 pixels; `filled` marks points that needed a
    larger one.
    """
    height, width = depth_mm.shape
    cols = np.clip(np.rint(pixels[:, 0]).astype(int), 0, width - 1)
    rows = np.clip(np.rint(pixels[:, 1]).astype(int), 0, height - 1)
    # The first window for every pixel at once (a preview looks up hundreds of comb tips); window
    # pixels off the image count as holes, as the image's edge clips the window.
    steps = np.arange(-window_radius_px, window_radius_px + 1)
    r, c = rows[:, None, None] + steps[:, None], cols[:, None, None] + steps
    window = depth_mm[np.clip(r, 0, height - 1), np.clip(c, 0, width - 1)].astype(np.float64)
    window[(window <= 0) | (r < 0) | (r >= height) | (c < 0) | (c >= width)] = np.nan
    window = window.reshape(len(pixels), -1)
    seen = np.isfinite(window).any(axis=1)
    z = np.full(len(pixels), np.nan)
    z[seen] = np.nanmedian(window[seen], axis=1) / 1000.0
    filled = np.zeros(len(pixels), dtype=bool)
    for i in np.flatnonzero(~seen):  # holes: grow the window
        row, col = rows[i], cols[i]
        for radius in range(window_radius_px + 1, max_hole_radius_px + 1):
            patch = depth_mm[max(row - radius, 0) : row + radius + 1, max(col - radius, 0) : col + radius + 1]
            valid = patch[patch > 0]
            if valid.size:
                z[i] = np.median(valid) / 1000.0
                filled[i] = True
                break
    missing = np.flatnonzero(np.isnan(z))
    if missing.size:
        raise MissingDepthError(missing, max_hole_radius_px)
    return z, filled


def smooth_along_path(points: np.ndarray, window: int) -> np.ndarray:
    """Centred moving average of (N, 3) points over `window` neighbours (odd), shrinking at the ends.

    Depth noise moves neighbouring points by a few mm across the hair; left in, it would make
    the comb (and the arm) shiver at the pixel spacing.
    """
    if window <= 1 or len(points) < 3:
        return points.copy()
    half = window // 2
    cumulative = np.vstack([np.zeros((1, 3)), np.cumsum(points, axis=0)])
    index = np.arange(len(points))
    reach = np.minimum(np.minimum(index, len(points) - 1 - index), half)  # symmetric, so ends stay put
    return (cumulative[index + reach + 1] - cumulative[index - reach]) / (2 * reach + 1)[:, None]
