"""Head tracking: how the head has moved since a reference frame, from the hair the camera sees.

A model fitted to the hair alone misplaces the head by 15-40 mm (`studies/head_sphere_study.py`):
the hair layer's thickness is unknown. The camera is mounted, though, so the head's motion can be
measured instead, by registering each frame's hair to the hair of a reference frame taken where
the head's position is known (where the arm was set up). The registration is projective ICP
(as KinectFusion's): current hair points, moved by the estimate, are projected into the reference
depth image, matched to the reference's surface there, and the motion minimising the
point-to-plane distances (Tukey-weighted) is solved for, a few times, coarse to fine.

Every frame starts from the shift of the hair's centroid, never from the last frame's motion. The
hair is a smooth, nearly round surface, along which point-to-plane ICP slides freely: warm-started
from the last frame, the error built up frame by frame, to 5-22 mm median (34 mm max) per style
and view over a 3 cm shift in the seat. The centroid, an absolute anchor, keeps it at 1.2 mm median
and 4.1 mm max over 243 frames of such shifts (`python -m studies.head_tracking_study --moving`,
its docstring's command).

Frames: camera frame, OpenCV axes, metres. `HeadMotion.T_cam` maps reference points of the head to
where they are now (camera frame); `in_base` gives the same in the base frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.geometry import back_project
from common.hair_plane import MAD_TO_SIGMA, TUKEY_C, hair_points

MAX_POINTS = 600
# Correspondences farther apart than this are dropped, and the iterations at each: coarse, then finer.
LEVELS = ((0.03, 2), (0.015, 1), (0.008, 2))
MIN_MATCHES = 100
CONVERGED_M = 1e-4  # a step this small ends a level's iterations


@dataclass(frozen=True)
class ReferenceSurface:
    """The reference frame's surface: vertices and normals per pixel (H, W, 3), camera frame, NaN
    where there is no depth or no hair, and the hair's centroid (3,)."""

    vertices: np.ndarray
    normals: np.ndarray
    centroid: np.ndarray
    K: np.ndarray

    @classmethod
    def from_frame(cls, depth_mm: np.ndarray, hair: np.ndarray, K: np.ndarray) -> ReferenceSurface:
        h, w = depth_mm.shape
        xs, ys = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
        z = np.where((depth_mm > 0) & hair, depth_mm * 0.001, np.nan)
        vertices = back_project(np.stack([xs, ys], axis=-1), z, K)
        # Normals from the neighbours right and below (NaN where either is missing), toward the camera.
        normals = np.full_like(vertices, np.nan)
        du, dv = vertices[:-1, 1:] - vertices[:-1, :-1], vertices[1:, :-1] - vertices[:-1, :-1]
        n = np.cross(du, dv)
        n /= np.linalg.norm(n, axis=-1, keepdims=True)
        n *= -np.sign(np.sum(n * vertices[:-1, :-1], axis=-1, keepdims=True))
        normals[:-1, :-1] = n
        centroid = np.nanmean(vertices[np.isfinite(vertices[..., 2])], axis=0)
        return cls(vertices, normals, centroid, np.asarray(K, dtype=np.float64))


@dataclass(frozen=True)
class HeadMotion:
    """T_cam (4, 4): the head's motion from the reference, camera frame. matched: points matched
    in the last iteration; rms_m: their weighted point-to-plane RMS; ok: enough matches."""

    T_cam: np.ndarray
    matched: int
    rms_m: float
    ok: bool

    def in_base(self, T_base_cam: np.ndarray) -> np.ndarray:
        """The same motion in the base frame (4, 4)."""
        return T_base_cam @ self.T_cam @ np.linalg.inv(T_base_cam)


def _rotation(w: np.ndarray) -> np.ndarray:
    """The rotation (3, 3) of rotation vector w (rad), by Rodrigues' formula."""
    angle = float(np.linalg.norm(w))
    if angle < 1e-12:
        return np.eye(3)
    kx, ky, kz = w / angle
    k = np.array([[0.0, -kz, ky], [kz, 0.0, -kx], [-ky, kx, 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def _step(points: np.ndarray, targets: np.ndarray, normals: np.ndarray) -> tuple[np.ndarray, float]:
    """The small rigid motion (4, 4) taking `points` toward the planes (targets, normals), Tukey
    weighted, and the weighted RMS of the distances before it."""
    r = np.sum((points - targets) * normals, axis=1)
    scale = max(MAD_TO_SIGMA * float(np.median(np.abs(r))), 5e-4)
    u = r / (TUKEY_C * scale)
    w = np.where(np.abs(u) < 1.0, (1.0 - u * u) ** 2, 0.0)
    px, py, pz = points.T
    nx, ny, nz = normals.T
    A = np.column_stack([py * nz - pz * ny, pz * nx - px * nz, px * ny - py * nx, nx, ny, nz])
    Aw = A * w[:, None]
    x = np.linalg.solve(Aw.T @ A + 1e-9 * np.eye(6), -(Aw.T @ r))
    T = np.eye(4)
    T[:3, :3] = _rotation(x[:3])
    T[:3, 3] = x[3:]
    return T, float(np.sqrt(np.sum(w * r * r) / max(np.sum(w), 1e-12)))


def track(reference: ReferenceSurface, depth_mm: np.ndarray, hair: np.ndarray, K: np.ndarray) -> HeadMotion:
    """The head's motion from `reference` to this frame (depth uint16 mm, hair mask bool)."""
    points = hair_points(hair, depth_mm, K, 0.001, max_points=MAX_POINTS)
    if len(points) < MIN_MATCHES:
        return HeadMotion(np.eye(4), 0, float("nan"), False)
    # The estimate is the head's motion M; registering maps current points back by M^-1, from the
    # centroid's shift.
    back = np.eye(4)
    back[:3, 3] = reference.centroid - points.mean(axis=0)
    h, w = reference.vertices.shape[:2]
    vertices, normals_at = reference.vertices.reshape(-1, 3), reference.normals.reshape(-1, 3)
    (fx, fy), (cx, cy) = np.diag(reference.K)[:2], reference.K[:2, 2]
    matched, rms = 0, float("nan")
    for near, count in LEVELS:
        for _ in range(count):
            moved = points @ back[:3, :3].T + back[:3, 3]
            u = np.round(moved[:, 0] / moved[:, 2] * fx + cx).astype(int)
            v = np.round(moved[:, 1] / moved[:, 2] * fy + cy).astype(int)
            inside = np.flatnonzero((u >= 0) & (u < w) & (v >= 0) & (v < h) & (moved[:, 2] > 0))
            at = v[inside] * w + u[inside]
            targets, normals = vertices[at], normals_at[at]
            gap = moved[inside] - targets
            good = np.isfinite(normals[:, 0]) & (np.einsum("ij,ij->i", gap, gap) < near * near)
            matched = int(good.sum())
            if matched < MIN_MATCHES:
                return HeadMotion(np.linalg.inv(back), matched, rms, False)
            step, rms = _step(moved[inside][good], targets[good], normals[good])
            back = step @ back
            if np.linalg.norm(step[:3, 3]) < CONVERGED_M:  # this level has converged: on to the next
                break
    return HeadMotion(np.linalg.inv(back), matched, rms, matched >= MIN_MATCHES)


@dataclass(frozen=True)
class HeadReference:
    """The reference frame a head estimate counts from: its depth (uint16 mm) and hair mask, the
    camera (K, T_base_cam) and where the head centre was then (base frame, m). Saved by
    `hairbot head-reference` as an .npz file."""

    depth_mm: np.ndarray
    hair: np.ndarray
    K: np.ndarray
    T_base_cam: np.ndarray
    head_centre_m: np.ndarray

    def save(self, path) -> None:
        np.savez_compressed(path, depth_mm=self.depth_mm, hair=self.hair, K=self.K, T_base_cam=self.T_base_cam,
                            head_centre_m=self.head_centre_m)

    @classmethod
    def load(cls, path) -> HeadReference:
        with np.load(path) as data:
            missing = {"depth_mm", "hair", "K", "T_base_cam", "head_centre_m"} - set(data.files)
            if missing:
                raise ValueError(f"{path}: not a head reference (missing {', '.join(sorted(missing))}); "
                                 "make one with `hairbot head-reference`")
            return cls(data["depth_mm"].astype(np.uint16), data["hair"].astype(bool), data["K"].astype(np.float64),
                       data["T_base_cam"].astype(np.float64), data["head_centre_m"].astype(np.float64).reshape(3))


@dataclass(frozen=True)
class Estimate:
    """One frame's head estimate: ok, centre (3,) and motion (4, 4) in the base frame, matched
    points, RMS (m), and why not when not ok."""

    ok: bool
    centre_m: np.ndarray
    motion: np.ndarray
    matched: int
    rms_m: float
    reason: str = ""


CAMERA_MOVED_M = 0.005  # a camera this far from where the reference was taken: its motion is not the head's


class HeadTracker:
    """Frame by frame, each frame on its own (see above), for one mounted camera and reference."""

    def __init__(self, reference: HeadReference) -> None:
        self.reference = reference
        self._surface = ReferenceSurface.from_frame(reference.depth_mm, reference.hair, reference.K)

    def update(self, depth_mm: np.ndarray, hair: np.ndarray, K: np.ndarray, T_base_cam: np.ndarray) -> Estimate:
        ref = self.reference
        if (np.linalg.norm(np.asarray(T_base_cam)[:3, 3] - ref.T_base_cam[:3, 3]) > CAMERA_MOVED_M
                or depth_mm.shape != ref.depth_mm.shape or not np.allclose(K, ref.K, atol=0.5)):
            return Estimate(False, ref.head_centre_m.copy(), np.eye(4), 0, 0.0,
                            "the camera is not where the head reference was taken: make a new one (`hairbot head-reference`)")
        motion = track(self._surface, depth_mm, hair, K)
        if not motion.ok:
            return Estimate(False, ref.head_centre_m.copy(), np.eye(4), motion.matched, 0.0,
                            f"too little hair matched the reference ({motion.matched} points)")
        M = motion.in_base(ref.T_base_cam)
        return Estimate(True, M[:3, :3] @ ref.head_centre_m + M[:3, 3], M, motion.matched, motion.rms_m)
