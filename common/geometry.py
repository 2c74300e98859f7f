"""Camera geometry, one home for every process: the Kinect v1's intrinsics, rigid transforms,
back-projection and projection through a pinhole camera.

Conventions: the camera frame is OpenCV's (x right, y down, z forward, metres); `T_base_cam`
(4x4, float64) maps camera-frame points into the robot's base frame (z up); pixels are (x, y)
with x right and y down; depth images are uint16 millimetres, 0 = no depth.
"""

from __future__ import annotations

import numpy as np

IMAGE_WIDTH, IMAGE_HEIGHT = 640, 480
# Kinect v1 colour camera, as commonly calibrated (fx ~ fy ~ 525 px at 640x480).
KINECT_V1_K = np.array([[525.0, 0.0, 319.5], [0.0, 525.0, 239.5], [0.0, 0.0, 1.0]])
_UP = np.array([0.0, 0.0, 1.0])


def invert_pose(T: np.ndarray) -> np.ndarray:
    """Inverse of a 4x4 rigid transform."""
    inv = np.eye(4)
    inv[:3, :3] = T[:3, :3].T
    inv[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return inv


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray = _UP) -> np.ndarray:
    """T_base_cam of a camera at `eye` looking at `target`, image "up" towards `up` (degenerate
    when looking along `up`)."""
    eye, target = np.asarray(eye, dtype=np.float64), np.asarray(target, dtype=np.float64)
    z = target - eye
    z = z / np.linalg.norm(z)
    x = np.cross(z, up)
    x = x / np.linalg.norm(x)
    y = np.cross(z, x)  # points down in the image
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, eye
    return T


def back_project(pixels: np.ndarray, z_m: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Camera-frame points (..., 3), metres, of pixels (..., 2) at depths z_m (...)."""
    x = (pixels[..., 0] - K[0, 2]) / K[0, 0] * z_m
    y = (pixels[..., 1] - K[1, 2]) / K[1, 1] * z_m
    return np.stack([x, y, np.broadcast_to(z_m, x.shape)], axis=-1)


def to_base(points_cam: np.ndarray, T_base_cam: np.ndarray) -> np.ndarray:
    """Camera-frame points (N, 3) into the base frame."""
    return points_cam @ T_base_cam[:3, :3].T + T_base_cam[:3, 3]


def to_camera(points_base: np.ndarray, T_base_cam: np.ndarray) -> np.ndarray:
    """Base-frame points (N, 3) into the camera frame."""
    return to_base(points_base, invert_pose(T_base_cam))


def project(points_base: np.ndarray, K: np.ndarray, T_base_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pixels (N, 2) and camera-frame depths z (N,) in metres of base-frame points (N, 3). Points
    at or behind the camera (z <= 1e-6) get finite but meaningless pixels: callers check z."""
    cam = to_camera(np.asarray(points_base, dtype=np.float64).reshape(-1, 3), T_base_cam)
    z = cam[:, 2]
    safe = np.where(z > 1e-6, z, 1e-6)
    px = np.column_stack([K[0, 0] * cam[:, 0] / safe + K[0, 2], K[1, 1] * cam[:, 1] / safe + K[1, 2]])
    return px, z
