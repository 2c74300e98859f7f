"""Where the comb will be in the image: the preview's comb poses projected through the camera.

The page draws this rather than the planner's pixel path, so what it animates is what the arm was
asked to do (after the depth lookup and the hair-plane offsets), not what was clicked.
"""

from __future__ import annotations

import numpy as np


def project_to_pixels(points_base: np.ndarray, K: np.ndarray, T_base_cam: np.ndarray) -> np.ndarray:
    """(N, 3) base-frame points (m) to (M, 2) pixels (x right, y down), dropping points behind the camera.

    K: 3x3 intrinsics (pixels); T_base_cam: 4x4 mapping camera-frame (OpenCV axes) points to the base frame."""
    points_base = np.asarray(points_base, dtype=np.float64).reshape(-1, 3)
    T_cam_base = np.linalg.inv(T_base_cam)
    cam = points_base @ T_cam_base[:3, :3].T + T_cam_base[:3, 3]
    cam = cam[cam[:, 2] > 1e-6]
    uv = cam @ K.T
    return uv[:, :2] / uv[:, 2:3]
