"""The hair plane H of the paper: a plane through the visible hair's 3D points, for orienting the comb.

The segmenter fits it to each frame's hair and publishes it with the mask; the trajectory service
points the comb's teeth along -normal and projects path tangents onto H (the paper's Sec.
"Trajectory Generation"). Hair on a head is curved, so the wanted plane is the one that best fits
the whole visible patch, not the flattest sub-patch RANSAC would pick; but the depth image also
brings outliers (flying pixels at the hair's edge, background seen through it, mask errors).
Hence iteratively reweighted least squares with Tukey's biweight on the point-to-plane
distances, started from the points within 3 MADs of the median depth.

Camera frame, OpenCV convention (x right, y down, z forward, metres). The normal is a unit
vector pointing toward the camera (normal . point < 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from common.geometry import back_project

MAD_TO_SIGMA = 1.4826  # sigma = 1.4826 x median absolute deviation for a normal distribution
TUKEY_C = 4.685  # Tukey's constant: 95% efficiency on Gaussian residuals
MIN_SCALE_M = 0.002  # below the Kinect's depth noise at ~0.8 m: keeps the weights from collapsing
MIN_POINTS = 20
CONVERGED_COS = 1e-10  # 1 - cos of the normal's turn between iterations: ~0.0008 degrees
CONVERGED_M = 1e-6  # the centroid's move between iterations


@dataclass(frozen=True)
class HairPlane:
    """point: (3,) metres, on the plane (the weighted centroid of the hair). normal: (3,), made a
    unit vector toward the camera (any length or sign is accepted). rms_m: weighted RMS
    point-to-plane distance of the fit, n_points: points it used (0 for a plane from elsewhere,
    e.g. a hair/mask message)."""

    point: np.ndarray
    normal: np.ndarray
    rms_m: float = 0.0
    n_points: int = 0

    def __post_init__(self) -> None:
        point = np.asarray(self.point, dtype=np.float64).reshape(3)
        normal = np.asarray(self.normal, dtype=np.float64).reshape(3)
        length = np.linalg.norm(normal)
        if not np.isfinite(length) or length < 1e-9:
            raise ValueError("HairPlane: the normal must be a non-zero vector")
        normal = normal / length
        if normal @ point > 0:  # the camera sits at the origin of its own frame
            normal = -normal
        object.__setattr__(self, "point", point)
        object.__setattr__(self, "normal", normal)

    def in_base(self, T_base_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The plane's point and normal in the base frame."""
        return T_base_cam[:3, :3] @ self.point + T_base_cam[:3, 3], T_base_cam[:3, :3] @ self.normal


def hair_points(
    mask: np.ndarray, depth: np.ndarray, K: np.ndarray, depth_scale: float, max_points: int = 5000
) -> np.ndarray:
    """(N, 3) camera-frame points, metres, of mask pixels with depth (a strided subsample of at
    most `max_points`). depth: uint16 (H, W), 0 = none; K: 3x3 intrinsics in pixels."""
    # cv2.findNonZero lists the pixels in np.nonzero's order, 3x faster over a 640x480 frame.
    found = cv2.findNonZero((np.asarray(mask, dtype=bool) & (depth > 0)).view(np.uint8))
    if found is None:
        return np.zeros((0, 3))
    found = found.reshape(-1, 2)
    step = max(1, len(found) // max_points)
    pixels = found[::step]
    z = depth[pixels[:, 1], pixels[:, 0]].astype(np.float64) * depth_scale
    return back_project(pixels.astype(np.float64), z, K)


def _weighted_plane(points: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    centroid = weights @ points / weights.sum()
    centred = points - centroid
    scatter = (centred * weights[:, None]).T @ centred
    _, vectors = np.linalg.eigh(scatter)  # ascending eigenvalues: the first is the normal
    return centroid, vectors[:, 0]


def fit_hair_plane(points: np.ndarray, iterations: int = 10) -> HairPlane | None:
    """Robust plane through (N, 3) camera-frame points; None with fewer than 20 points."""
    if len(points) < MIN_POINTS:
        return None
    z = points[:, 2]
    z_median = np.median(z)
    z_spread = max(MAD_TO_SIGMA * np.median(np.abs(z - z_median)), MIN_SCALE_M)
    weights = (np.abs(z - z_median) <= 3.0 * z_spread).astype(np.float64)
    if weights.sum() < 3:
        return None
    centroid, normal = _weighted_plane(points, weights)
    for _ in range(iterations):
        residual = (points - centroid) @ normal
        scale = max(MAD_TO_SIGMA * np.median(np.abs(residual)), MIN_SCALE_M)
        u = residual / (TUKEY_C * scale)
        weights = np.where(np.abs(u) < 1.0, (1.0 - u**2) ** 2, 0.0)
        previous = centroid, normal
        centroid, normal = _weighted_plane(points, weights)
        # Converged: a fixed point of the reweighting (on the sim's views after 5-9 of the 10).
        if abs(normal @ previous[1]) > 1.0 - CONVERGED_COS and np.linalg.norm(centroid - previous[0]) < CONVERGED_M:
            break
    residual = (points - centroid) @ normal
    rms = float(np.sqrt(weights @ residual**2 / weights.sum()))
    return HairPlane(point=centroid, normal=normal, rms_m=rms, n_points=len(points))
