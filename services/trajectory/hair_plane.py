"""The hair plane H of the paper: a least-squares plane through the visible hair's 3D points.

The points are the depth pixels under the hair mask, back-projected into the camera frame; the
plane's normal is the direction of least variance (smallest singular vector). The normal is
oriented toward the camera, i.e. out of the hair, so that -normal points into it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.trajectory.depth_lookup import back_project


@dataclass(frozen=True)
class HairPlane:
    """A plane in the camera frame: a point on it (m) and its unit normal, pointing at the camera."""

    point: np.ndarray
    normal: np.ndarray

    def __post_init__(self) -> None:
        point = np.asarray(self.point, dtype=np.float64).reshape(3)
        normal = np.asarray(self.normal, dtype=np.float64).reshape(3)
        length = np.linalg.norm(normal)
        if not np.isfinite(length) or length < 1e-9:
            raise ValueError("HairPlane: the normal must be a non-zero vector")
        normal = normal / length
        if normal @ -point < 0:  # the camera sits at the origin of its own frame
            normal = -normal
        object.__setattr__(self, "point", point)
        object.__setattr__(self, "normal", normal)

    def in_base(self, T_base_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The plane's point and normal in the base frame."""
        return T_base_cam[:3, :3] @ self.point + T_base_cam[:3, 3], T_base_cam[:3, :3] @ self.normal


def fit_hair_plane(depth_mm: np.ndarray, mask: np.ndarray, K: np.ndarray, max_points: int = 4000) -> HairPlane:
    """Fit H to the valid depth pixels under `mask` (H, W) bool; at most `max_points` evenly spread."""
    rows, cols = np.nonzero(mask & (depth_mm > 0))
    if rows.size < 3:
        raise ValueError("fit_hair_plane: fewer than 3 hair pixels have depth")
    step = max(1, rows.size // max_points)
    pixels = np.column_stack([cols[::step], rows[::step]]).astype(np.float64)
    points = back_project(pixels, depth_mm[rows[::step], cols[::step]] / 1000.0, K)
    centroid = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centroid, full_matrices=False)
    return HairPlane(centroid, vt[-1])
