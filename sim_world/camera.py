"""The virtual Kinect v1 camera: intrinsics, the standard viewpoints and pinhole projection.

Conventions: camera frame is OpenCV's (x right, y down, z forward, metres); `T_base_cam` (4x4,
float64) maps camera-frame points into the robot base frame. Views are named relative to the
person, who faces +x of the head frame: "front" looks at the face, "left" from the person's left
(+y), "right" from -y, "back" from behind (-x, where the arm stands).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

WIDTH = 640
HEIGHT = 480
# Kinect v1 colour camera, as commonly calibrated (fx ~ fy ~ 525 px at 640x480).
KINECT_V1_K = np.array([[525.0, 0.0, 319.5], [0.0, 525.0, 239.5], [0.0, 0.0, 1.0]])
# Distance from camera to head centre, and how far above the head centre the camera sits.
VIEW_DISTANCE_M = 0.8
VIEW_ELEVATION_M = 0.12
# Azimuth of each view's camera around the head, in the head frame (0 = in front of the face).
VIEW_AZIMUTH_RAD = {"front": 0.0, "left": np.pi / 2, "right": -np.pi / 2, "back": np.pi}
VIEWS = ("left", "front", "right")  # the paper's three viewpoints; "back" is extra
_UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class Camera:
    """A pinhole camera: intrinsics K (3x3, pixels) and pose T_base_cam (4x4, metres)."""

    K: np.ndarray
    T_base_cam: np.ndarray
    width: int = WIDTH
    height: int = HEIGHT

    def project(self, points_base: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Project (N, 3) base-frame points; returns (N, 2) pixel (x, y) and (N,) depth z in metres."""
        cam = self.to_camera(points_base)
        z = cam[:, 2]
        safe = np.where(z > 1e-6, z, 1e-6)
        px = np.empty((len(cam), 2))
        px[:, 0] = self.K[0, 0] * cam[:, 0] / safe + self.K[0, 2]
        px[:, 1] = self.K[1, 1] * cam[:, 1] / safe + self.K[1, 2]
        return px, z

    def to_camera(self, points_base: np.ndarray) -> np.ndarray:
        """(N, 3) base-frame points into the camera frame."""
        T_cam_base = invert_pose(self.T_base_cam)
        return points_base @ T_cam_base[:3, :3].T + T_cam_base[:3, 3]

    def pixel_rays(self) -> np.ndarray:
        """(H, W, 3) unit ray directions in the camera frame through every pixel centre."""
        xs, ys = np.meshgrid(np.arange(self.width, dtype=np.float64), np.arange(self.height, dtype=np.float64))
        d = np.stack([(xs - self.K[0, 2]) / self.K[0, 0], (ys - self.K[1, 2]) / self.K[1, 1], np.ones_like(xs)], -1)
        return d / np.linalg.norm(d, axis=-1, keepdims=True)


def invert_pose(T: np.ndarray) -> np.ndarray:
    """Inverse of a 4x4 rigid transform."""
    inv = np.eye(4)
    inv[:3, :3] = T[:3, :3].T
    inv[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return inv


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray = _UP) -> np.ndarray:
    """T_base_cam of an OpenCV camera at `eye` looking at `target`, image "up" towards `up`."""
    z = target - eye
    z = z / np.linalg.norm(z)
    x = np.cross(z, up)
    x = x / np.linalg.norm(x)
    y = np.cross(z, x)  # points down in the image
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, eye
    return T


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
