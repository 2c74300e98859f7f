"""The shared default scene, reduced to a sphere: a head seen by a Kinect-like pinhole camera.

Used by the trajectory benchmark, the reachability study and the tests to make depth images,
camera poses and pixel paths whose 3D truth is known; the simulated world (world.py) is the full
simulation.
Conventions: base frame in metres (z up, the person faces +x); camera frame OpenCV (x right,
y down, z forward); depth uint16 millimetres, 0 = no depth; images 640x480.
"""

from __future__ import annotations

import numpy as np

from common.geometry import IMAGE_HEIGHT, IMAGE_WIDTH, KINECT_V1_K, look_at
from common.geometry import project as project_with_depth
from common.hair_plane import HairPlane, fit_hair_plane, hair_points
from sim_world.head import DEFAULT_CENTRE_M

HEAD_CENTRE_M = np.array(DEFAULT_CENTRE_M)  # the shared default scene
HEAD_RADIUS_M = 0.09
KINECT_K = KINECT_V1_K
# Horizontal direction from the head to the camera, per view (relative to the person).
VIEW_DIRECTIONS = {"front": (1.0, 0.0), "left": (0.0, 1.0), "right": (0.0, -1.0)}


def camera_pose(view: str, centre: np.ndarray = HEAD_CENTRE_M, distance_m: float = 0.8, elevation_deg: float = 15.0) -> np.ndarray:
    """T_base_cam for the "left", "front" or "right" view: `distance_m` from the head, a little above it."""
    if view not in VIEW_DIRECTIONS:
        raise ValueError(f"unknown view {view!r}; choose one of {sorted(VIEW_DIRECTIONS)}")
    dx, dy = VIEW_DIRECTIONS[view]
    elevation = np.radians(elevation_deg)
    offset = distance_m * np.array([dx * np.cos(elevation), dy * np.cos(elevation), np.sin(elevation)])
    return look_at(np.asarray(centre) + offset, centre)


def render_sphere_depth(
    T_base_cam: np.ndarray, K: np.ndarray = KINECT_K, centre: np.ndarray = HEAD_CENTRE_M, radius_m: float = HEAD_RADIUS_M
) -> np.ndarray:
    """Depth image (H, W) uint16 mm of the sphere, 0 where a pixel's ray misses it."""
    width, height = IMAGE_WIDTH, IMAGE_HEIGHT
    xs, ys = np.meshgrid(np.arange(width), np.arange(height))
    rays = np.stack([(xs - K[0, 2]) / K[0, 0], (ys - K[1, 2]) / K[1, 1], np.ones_like(xs, dtype=float)], -1)
    c = (np.linalg.inv(T_base_cam) @ np.append(centre, 1.0))[:3]
    # Point z*ray on the sphere: |z ray - c|^2 = r^2, a quadratic in z; take the nearer root.
    a = np.sum(rays * rays, -1)
    b = -2.0 * rays @ c
    disc = b * b - 4 * a * (c @ c - radius_m**2)
    z = np.where(disc >= 0, (-b - np.sqrt(np.maximum(disc, 0))) / (2 * a), 0.0)
    return np.round(np.clip(z, 0, None) * 1000.0).astype(np.uint16)


def project(points_base: np.ndarray, T_base_cam: np.ndarray, K: np.ndarray = KINECT_K) -> np.ndarray:
    """Pixel coordinates (N, 2), (x right, y down), of base-frame points (N, 3) in front of the camera."""
    return project_with_depth(points_base, K, T_base_cam)[0]


def arc_on_sphere(
    start_dir: np.ndarray, end_dir: np.ndarray, n: int, centre: np.ndarray = HEAD_CENTRE_M, radius_m: float = HEAD_RADIUS_M
) -> np.ndarray:
    """n points (n, 3) on the great circle from centre + r*start_dir to centre + r*end_dir."""
    a = np.asarray(start_dir, float) / np.linalg.norm(start_dir)
    b = np.asarray(end_dir, float) / np.linalg.norm(end_dir)
    angle = np.arccos(np.clip(a @ b, -1, 1))
    t = np.linspace(0.0, 1.0, n)[:, None]
    dirs = (np.sin((1 - t) * angle) * a + np.sin(t * angle) * b) / np.sin(angle)
    return np.asarray(centre) + radius_m * dirs


def sphere_hair_plane(depth_mm: np.ndarray, K: np.ndarray = KINECT_K) -> HairPlane:
    """The plain least-squares plane through (at most 4000 of) the sphere's depth pixels. The
    scene has no outliers to reweight, so no IRLS iterations: the plane its figures were made with."""
    return fit_hair_plane(hair_points(depth_mm > 0, depth_mm, K, 0.001, max_points=4000), iterations=0)

