"""Where the comb is, or will be, in the image: comb poses and the arm's joint state projected through the camera.

The page draws these rather than the planner's pixel path, so what it animates is what the arm was
asked to do (after the depth lookup, approach and retreat) and, while it runs, where the arm's comb
really is (forward kinematics of arm/state's joint angles with the comb tool the trajectory uses).
"""

from __future__ import annotations

import numpy as np

from common.geometry import project
from common.jaco.model import comb_tool, forward_kinematics

_COMB = comb_tool()


def project_to_pixels(points_base: np.ndarray, K: np.ndarray, T_base_cam: np.ndarray) -> np.ndarray:
    """(N, 3) base-frame points (m) to (M, 2) pixels (x right, y down), dropping points behind the camera.

    K: 3x3 intrinsics (pixels); T_base_cam: 4x4 mapping camera-frame (OpenCV axes) points to the base frame."""
    px, z = project(points_base, K, T_base_cam)
    return px[z > 1e-6]


def comb_pixel(q: np.ndarray, K: np.ndarray, T_base_cam: np.ndarray) -> tuple[float, float] | None:
    """Pixel of the comb's teeth tips for joint angles q (6,) rad (Kinova SDK convention); None if behind the camera."""
    px = project_to_pixels(forward_kinematics(q, _COMB)[:3, 3], K, T_base_cam)
    return (float(px[0, 0]), float(px[0, 1])) if len(px) else None
