"""The virtual Kinect v1 camera: the standard viewpoints around the head, and a pinhole camera.

Conventions are common/geometry.py's, where the intrinsics and the transforms live. Views are named relative to the
person, who faces +x of the head frame: "front" looks at the face, "left" from the person's left
(+y), "right" from -y, "back" from behind (-x, where the arm stands).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.geometry import IMAGE_HEIGHT as HEIGHT
from common.geometry import IMAGE_WIDTH as WIDTH
from common.geometry import KINECT_V1_K, look_at, project, to_camera

# Distance from camera to head centre, and how far above the head centre the camera sits.
VIEW_DISTANCE_M = 0.8
VIEW_ELEVATION_M = 0.12
# Azimuth of each view's camera around the head, in the head frame (0 = in front of the face).
VIEW_AZIMUTH_RAD = {"front": 0.0, "left": np.pi / 2, "right": -np.pi / 2, "back": np.pi}
VIEWS = ("left", "front", "right")  # the paper's three viewpoints; "back" is extra


@dataclass(frozen=True)
class Camera:
    """A pinhole camera: intrinsics K (3x3, pixels) and pose T_base_cam (4x4, metres)."""

    K: np.ndarray
    T_base_cam: np.ndarray
    width: int = WIDTH
    height: int = HEIGHT

    def project(self, points_base: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Project (N, 3) base-frame points; returns (N, 2) pixel (x, y) and (N,) depth z in metres."""
        return project(points_base, self.K, self.T_base_cam)

    def to_camera(self, points_base: np.ndarray) -> np.ndarray:
        """(N, 3) base-frame points into the camera frame."""
        return to_camera(points_base, self.T_base_cam)

    def pixel_rays(self) -> np.ndarray:
        """(H, W, 3) unit ray directions in the camera frame through every pixel centre."""
        xs, ys = np.meshgrid(np.arange(self.width, dtype=np.float64), np.arange(self.height, dtype=np.float64))
        d = np.stack([(xs - self.K[0, 2]) / self.K[0, 0], (ys - self.K[1, 2]) / self.K[1, 1], np.ones_like(xs)], -1)
        return d / np.linalg.norm(d, axis=-1, keepdims=True)


def view_camera(
    view: str,
    T_base_head: np.ndarray,
    distance_m: float = VIEW_DISTANCE_M,
    elevation_m: float = VIEW_ELEVATION_M,
    azimuth_jitter_rad: float = 0.0,
) -> Camera:
    """The Kinect looking at the head centre from one of the named views (see VIEW_AZIMUTH_RAD)."""
    if view not in VIEW_AZIMUTH_RAD:
        raise ValueError(f"unknown view {view!r}; allowed: {', '.join(VIEW_AZIMUTH_RAD)}")
    a = VIEW_AZIMUTH_RAD[view] + azimuth_jitter_rad
    horizontal = np.sqrt(max(distance_m**2 - elevation_m**2, 1e-6))
    eye_head = np.array([horizontal * np.cos(a), horizontal * np.sin(a), elevation_m])
    eye = T_base_head[:3, :3] @ eye_head + T_base_head[:3, 3]
    return Camera(K=KINECT_V1_K.copy(), T_base_cam=look_at(eye, T_base_head[:3, 3]))
