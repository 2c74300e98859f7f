"""An independent structure-tensor orientation estimate (the paper's Algorithm 2), for checking
the renderer's ground truth; deliberately not shared with the production code it checks."""

from __future__ import annotations

import cv2
import numpy as np


def structure_tensor_orientation(rgb: np.ndarray, k_delta: int = 3, k_e: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """Orientation (radians [0, pi), along the strands) and coherence (0..1) of an RGB image."""
    gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY).astype(np.float32) / 255.0
    ix = cv2.Sobel(gray, cv2.CV_32F, 1, 0, ksize=k_delta)
    iy = cv2.Sobel(gray, cv2.CV_32F, 0, 1, ksize=k_delta)
    j11 = cv2.blur(ix * ix, (k_e, k_e))
    j12 = cv2.blur(ix * iy, (k_e, k_e))
    j22 = cv2.blur(iy * iy, (k_e, k_e))
    # Gradient direction is 0.5 atan2(2 J12, J11 - J22); strands run at right angles to it.
    theta = (0.5 * np.arctan2(2.0 * j12, j11 - j22) + np.pi / 2) % np.pi
    coherence = np.sqrt((j11 - j22) ** 2 + 4.0 * j12**2) / np.maximum(j11 + j22, 1e-9)
    return theta.astype(np.float32), coherence.astype(np.float32)


def angle_difference(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Absolute difference of orientations modulo pi, in [0, pi/2]."""
    d = np.abs(a - b) % np.pi
    return np.minimum(d, np.pi - d)
