"""One frame of the simulated Kinect with its ground truth."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class SimFrame:
    """A 640x480 colour + registered depth frame and what is really there.

    rgb (H, W, 3) uint8; depth_mm (H, W) uint16 as the Kinect would give it (0 = no depth);
    depth_clean_mm the exact depth of the scene (uint16 mm, 0 where nothing within 65 m);
    hair_mask (H, W) bool; orientation (H, W) float32 radians in [0, pi) in image axes, NaN off
    hair; orientation_confidence (H, W) float32 0..1; K (3, 3); T_base_cam (4, 4) camera to base;
    T_base_head (4, 4) the head pose at time t (s); view the viewpoint's name.
    """

    rgb: np.ndarray
    depth_mm: np.ndarray
    depth_clean_mm: np.ndarray
    hair_mask: np.ndarray
    orientation: np.ndarray
    orientation_confidence: np.ndarray
    K: np.ndarray
    T_base_cam: np.ndarray
    T_base_head: np.ndarray
    t: float
    view: str
