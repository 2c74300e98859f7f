"""Sphere tracing of the head's signed distance field: exact per-pixel depth, normals and surface points."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from common.geometry import invert_pose

from .camera import Camera
from .head import Head

# Bounding sphere of head, neck and shoulders in the head frame (unit scale), metres.
_BOUND_CENTRE = np.array([-0.02, 0.0, -0.20])
_BOUND_RADIUS = 0.46
_HIT_M = 2e-4
_MAX_STEPS = 80
_COARSE = 4  # pixels between rays of the coarse pass


@dataclass
class HeadHits:
    """Per-pixel result of tracing the head from one camera (H, W arrays)."""

    hit: np.ndarray  # bool
    depth_m: np.ndarray  # float64, camera-frame z of the surface; inf where no hit
    points_head: np.ndarray  # (H, W, 3) surface points in the head frame (valid where hit)
    normals_head: np.ndarray  # (H, W, 3) outward unit normals in the head frame
    rays_head: np.ndarray  # (H, W, 3) unit view rays in the head frame (camera to surface)


def _march(head: Head, origin: np.ndarray, dirs: np.ndarray, t_now: np.ndarray, t_far: np.ndarray) -> np.ndarray:
    """Sphere-trace rays origin + t dirs from t_now; returns hit distance t, inf on a miss."""
    t = np.full(len(dirs), np.inf)
    active = np.arange(len(dirs))
    for _ in range(_MAX_STEPS):
        if len(active) == 0:
            break
        d = head.sdf(origin + t_now[:, None] * dirs[active])
        done = d < _HIT_M
        t[active[done]] = t_now[done]
        keep = ~done & (t_now < t_far)
        active, t_now, t_far = active[keep], t_now[keep] + 0.95 * d[keep], t_far[keep]
    return t


def trace_head(head: Head, camera: Camera, T_base_head: np.ndarray) -> HeadHits:
    """Trace every pixel of `camera` against `head` posed at T_base_head.

    A coarse pass (every 4th pixel) finds where the person is and how far; only full-resolution
    rays near a coarse hit are traced, starting just before the nearest coarse hit."""
    h, w = camera.height, camera.width
    T_head_cam = invert_pose(T_base_head) @ camera.T_base_cam
    rays_cam = camera.pixel_rays()
    dirs = rays_cam.reshape(-1, 3) @ T_head_cam[:3, :3].T
    origin = T_head_cam[:3, 3]
    # Coarse pass inside the bounding sphere.
    coarse = dirs.reshape(h, w, 3)[_COARSE // 2 :: _COARSE, _COARSE // 2 :: _COARSE].reshape(-1, 3)
    centre, radius = _BOUND_CENTRE * head.params.scale, _BOUND_RADIUS * head.params.scale
    oc = origin - centre
    b = coarse @ oc
    disc = np.maximum(b * b - (oc @ oc - radius * radius), 0.0)
    t_in, t_out = np.maximum(-b - np.sqrt(disc), 0.0), np.where(disc > 0, -b + np.sqrt(disc), 0.0)
    t_coarse = _march(head, origin, coarse, t_in, t_out).reshape(h // _COARSE, w // _COARSE).astype(np.float32)
    # Each fine ray starts 3 cm before the nearest coarse hit around it, and stops 25 cm after.
    t_min = cv2.erode(np.where(np.isfinite(t_coarse), t_coarse, np.float32(1e3)), np.ones((3, 3), np.uint8))
    t_min = cv2.resize(t_min, (w, h), interpolation=cv2.INTER_NEAREST).reshape(-1)
    todo = np.nonzero(t_min < 1e3)[0]
    t = np.full(len(dirs), np.inf)
    t_start = np.maximum(t_min[todo].astype(np.float64) - 0.03, 0.0)
    t[todo] = _march(head, origin, dirs[todo], t_start, t_start + 0.25)
    hit = np.isfinite(t)
    points = np.zeros((len(dirs), 3))
    normals = np.zeros((len(dirs), 3))
    points[hit] = origin + t[hit, None] * dirs[hit]
    normals[hit] = head.normal(points[hit])
    depth = np.where(hit, t * rays_cam.reshape(-1, 3)[:, 2], np.inf)
    return HeadHits(
        hit=hit.reshape(h, w),
        depth_m=depth.reshape(h, w),
        points_head=points.reshape(h, w, 3),
        normals_head=normals.reshape(h, w, 3),
        rays_head=dirs.reshape(h, w, 3),
    )
