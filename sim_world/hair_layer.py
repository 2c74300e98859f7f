"""The hair layer: how thick the hair lying on the head is, by direction from the head centre.

Built from the strands as they are now (so combing flat thins it), it tells the contact model
where the comb enters the hair and the shader how deep in the hair mass a strand lies.
"""

from __future__ import annotations

import cv2
import numpy as np

_BINS = (32, 64)  # elevation x azimuth
HANGING_M = 0.05  # hair further than this from the head hangs free: not part of the layer on it


def _bins(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    el = np.arctan2(p[:, 2], np.hypot(p[:, 0], p[:, 1]))
    az = np.arctan2(p[:, 1], p[:, 0])
    i = np.clip(((el + np.pi / 2) / np.pi * _BINS[0]).astype(int), 0, _BINS[0] - 1)
    j = np.clip(((az + np.pi) / (2 * np.pi) * _BINS[1]).astype(int), 0, _BINS[1] - 1)
    return i, j


class HairLayer:
    """Thickness (m) of the hair over the head, from strand vertices (head frame) and their heights."""

    def __init__(self, points_head: np.ndarray, height_m: np.ndarray) -> None:
        pts, hgt = points_head.reshape(-1, 3), height_m.reshape(-1)
        lying = hgt < HANGING_M
        i, j = _bins(pts[lying])
        top = np.zeros(_BINS, np.float32)
        np.maximum.at(top, (i, j), hgt[lying].astype(np.float32))
        # Fill the gaps between strands; keep the layer smooth.
        self.map = cv2.GaussianBlur(cv2.dilate(top, np.ones((3, 3), np.uint8)), (0, 0), 1.0)

    def thickness(self, p: np.ndarray) -> np.ndarray:
        """(N,) thickness of the layer in the direction of head-frame points p (N, 3)."""
        i, j = _bins(p)
        return self.map[i, j]
