"""Where a simulated user clicks on the hair: start points for the studies (eval-paths, click study).

A user aims at hair, not at its outline (where the Kinect has no depth and the mask is least
sure), so clicks are drawn uniformly on the hair mask eroded by `EDGE_MARGIN_PX`.
"""

from __future__ import annotations

import cv2
import numpy as np

EDGE_MARGIN_PX = 4


def sample_clicks(mask: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """(count, 2) float64 pixel (x, y) clicks drawn uniformly on `mask` (H, W) eroded by
    EDGE_MARGIN_PX, never the same pixel twice while there are enough pixels. A mask too thin to
    survive the erosion is used as it is; raises ValueError on an empty mask."""
    hair = np.asarray(mask, bool)
    if not hair.any():
        raise ValueError("cannot click on an empty hair mask")
    size = 2 * EDGE_MARGIN_PX + 1
    inner = cv2.erode(hair.astype(np.uint8), np.ones((size, size), np.uint8)) > 0
    rows, cols = np.nonzero(inner if inner.any() else hair)
    pick = rng.choice(len(rows), size=count, replace=len(rows) < count)
    return np.column_stack([cols[pick], rows[pick]]).astype(np.float64)
