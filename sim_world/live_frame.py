"""The live frame: still view layers moved with the person's small motion, plus fresh sensor noise.

A seated person sways by a few millimetres and about a degree. For motion that small the image of
the head moves by an affine map, fitted each frame to the exact projection of anchor points on the
person, and its depth by a fitted plane, so a frame costs a few image warps instead of a re-render.
Exact at zero motion; for sway of up to ~5 px the parallax it ignores puts anchor points a median
~0.9 px (at most ~2 px) from their exact projection (tested). Image and 2D ground truth are
warped together, so they always agree with each other.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from common.geometry import invert_pose

from .appearance import Appearance
from .head import rigid
from .kinect_noise import kinect_depth_mm
from .sim_frame import SimFrame
from .view_render import ViewLayers

_PIVOT_HEAD = np.array([-0.02, 0.0, -0.12])  # the neck, head frame (m)


@dataclass(frozen=True)
class HeadMotion:
    """Sway as sums of sines: amplitudes (rad, m), frequencies (Hz); zero at t = 0."""

    rot_amp_rad: np.ndarray  # (3, 2) yaw, pitch, roll
    trans_amp_m: np.ndarray  # (3, 2)
    freq_hz: np.ndarray  # (6, 2)

    @classmethod
    def sample(cls, rng: np.random.Generator, scale: float = 1.0) -> HeadMotion:
        """Random sway; scale 0 holds the head still."""
        return cls(
            rot_amp_rad=np.radians(0.6) * scale * rng.uniform(0.3, 1.0, (3, 2)),
            trans_amp_m=0.003 * scale * rng.uniform(0.3, 1.0, (3, 2)),
            freq_hz=rng.uniform(0.05, 0.4, (6, 2)),
        )

    def delta(self, t: float) -> np.ndarray:
        """4x4 head-frame motion at time t (s), about the neck."""
        wave = np.sin(2 * np.pi * self.freq_hz * t)
        r = (self.rot_amp_rad * wave[:3]).sum(1)
        d = (self.trans_amp_m * wave[3:]).sum(1)
        back = np.eye(4)
        back[:3, 3] = -_PIVOT_HEAD
        return rigid(r[0], r[1], r[2], _PIVOT_HEAD + d) @ back


@dataclass(frozen=True)
class HeadShift:
    """The person shifts in the seat: the head moves by `offset_m` (base frame) from `start_s`,
    over `duration_s` (a smoothstep, so it starts and ends at rest)."""

    offset_m: tuple[float, float, float]
    start_s: float
    duration_s: float = 0.3

    def __post_init__(self) -> None:
        if self.duration_s <= 0.0:
            raise ValueError("a head shift needs a positive duration")

    def at(self, t: float) -> np.ndarray:
        """How far the head has shifted at time t (s), base frame (m)."""
        x = min(max((t - self.start_s) / self.duration_s, 0.0), 1.0)
        return np.asarray(self.offset_m, dtype=np.float64) * (x * x * (3.0 - 2.0 * x))


def anchor_points(layers: ViewLayers, rng: np.random.Generator, count: int = 300) -> np.ndarray:
    """(N, 3) camera-frame points on the person, back-projected from the view's depth."""
    ys, xs = np.nonzero(np.isfinite(layers.fg_depth_m))
    pick = rng.choice(len(xs), size=min(count, len(xs)), replace=False)
    x, y = xs[pick].astype(np.float64), ys[pick].astype(np.float64)
    z = layers.fg_depth_m[ys[pick], xs[pick]].astype(np.float64)
    K = layers.camera.K
    return np.stack([(x - K[0, 2]) * z / K[0, 0], (y - K[1, 2]) * z / K[1, 1], z], -1)


def _project(K: np.ndarray, p: np.ndarray) -> np.ndarray:
    return np.stack([K[0, 0] * p[:, 0] / p[:, 2] + K[0, 2], K[1, 1] * p[:, 1] / p[:, 2] + K[1, 2]], -1)


def image_motion(
    layers: ViewLayers, anchors_cam: np.ndarray, T_base_head_rest: np.ndarray, delta: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(2x3 affine from rest to moved pixels, (3,) depth change plane dz = a x + b y + c in m)."""
    T_cam_head = invert_pose(layers.camera.T_base_cam) @ T_base_head_rest
    M = T_cam_head @ delta @ invert_pose(T_cam_head)
    moved = anchors_cam @ M[:3, :3].T + M[:3, 3]
    src, dst = _project(layers.camera.K, anchors_cam), _project(layers.camera.K, moved)
    ones = np.ones((len(src), 1))
    A = np.linalg.lstsq(np.hstack([src, ones]), dst, rcond=None)[0].T
    plane = np.linalg.lstsq(np.hstack([dst, ones]), moved[:, 2] - anchors_cam[:, 2], rcond=None)[0]
    return A, plane


_MARGIN = 32  # noise banks are this much larger than a frame; each frame reads a random window


class LiveView:
    """One view's layers packed for fast per-frame warping, with banks of sensor noise."""

    def __init__(self, layers: ViewLayers, app: Appearance, rng: np.random.Generator) -> None:
        self.layers, self.app = layers, app
        h, w = layers.fg_alpha.shape
        self.anchors = anchor_points(layers, rng)
        depth_fg = np.where(np.isfinite(layers.fg_depth_m), layers.fg_depth_m, 0.0)
        # Optical blur is linear, so it is applied to the still layers once, not to every frame.
        blur = (lambda a: cv2.GaussianBlur(a, (0, 0), app.blur_px)) if app.blur_px > 0.35 else (lambda a: a)
        # Two 4-channel images (cv2 warps up to 4 channels fast): interpolated colour and coverage;
        # exact values (nearest pixel): depth, orientation (-1 off hair), confidence, dropout.
        # Colour is stored un-premultiplied (the room's colour where the person is absent), so that
        # one cv2.blendLinear composites a frame.
        fg, alpha = blur(layers.fg_rgb.astype(np.float32)), blur(layers.fg_alpha.astype(np.float32))
        bg = blur(layers.bg_rgb)
        straight = np.where(alpha[..., None] > 1e-3, fg / np.maximum(alpha, 1e-3)[..., None], bg)
        self.colour = np.dstack([np.clip(straight, 0.0, 1.0), alpha]).astype(np.float32)
        self.bg_rgb = bg
        self.exact = np.dstack(
            [
                depth_fg,
                np.where(layers.hair_mask, np.nan_to_num(layers.orientation), -1.0),
                layers.confidence,
                layers.dropout,
            ]
        ).astype(np.float32)
        self.xs, self.ys = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
        ys, xs = np.nonzero(np.isfinite(layers.fg_depth_m) | (layers.fg_alpha > 0) | layers.hair_mask)
        self.box = (int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1)  # the person at rest
        size = (h + _MARGIN, w + _MARGIN)
        self.rgb_noise = rng.standard_normal((*size, 3), dtype=np.float32) * np.float32(app.noise_dn / 255.0)
        self.depth_normal = rng.standard_normal(size, dtype=np.float32)
        self.depth_uniform = rng.random(size, dtype=np.float32)

    def _moved_box(self, A: np.ndarray) -> tuple[int, int, int, int]:
        """The person's box moved by A, grown by the largest corner motion, inside the image."""
        x0, y0, x1, y1 = self.box
        corners = np.array([[x0, y0], [x1, y0], [x0, y1], [x1, y1]], float)
        grow = int(np.ceil(np.abs(corners @ A[:, :2].T + A[:, 2] - corners).max())) + 2
        h, w = self.layers.fg_alpha.shape
        return max(x0 - grow, 0), max(y0 - grow, 0), min(x1 + grow, w), min(y1 + grow, h)

    def sense(self, A: np.ndarray, plane: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """What the camera senses at this motion: `frame`'s colour (uint8) and depth (uint16 mm),
        from the same draws of `rng`, without the ground truth (2-3 ms of a live frame's ~12)."""
        rgb_u8, depth_mm, _, _, _ = self._sensed(A, plane, rng)
        return rgb_u8, depth_mm

    def _sensed(self, A: np.ndarray, plane: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, ...]:
        """Colour and Kinect depth, and what the ground truth is made of: the warped exact layer
        (clean depth, orientation, confidence, dropout in the person's box), that box and the
        clean depth of the whole frame. Only the box around the person is warped and composited;
        the rest of the frame is the room."""
        layers = self.layers
        h, w = layers.fg_alpha.shape
        x0, y0, x1, y1 = self._moved_box(A)
        box = (slice(y0, y1), slice(x0, x1))
        A_box = A - np.array([[0.0, 0.0, x0], [0.0, 0.0, y0]])
        colour = cv2.warpAffine(self.colour, A_box, (x1 - x0, y1 - y0), flags=cv2.INTER_LINEAR)
        exact = cv2.warpAffine(
            self.exact, A_box, (x1 - x0, y1 - y0), flags=cv2.INTER_NEAREST, borderValue=(0.0, -1.0, 0.0, 0.0)
        )
        alpha = np.ascontiguousarray(colour[..., 3])
        rgb = self.bg_rgb.copy()
        rgb[box] = cv2.blendLinear(np.ascontiguousarray(colour[..., :3]), self.bg_rgb[box], alpha, 1.0 - alpha)
        oy, ox = (int(v) for v in rng.integers(0, _MARGIN, 2))
        # Auto-exposure hunts a little from frame to frame; sensor noise is fresh each frame.
        gain = 255.0 * (1.0 + rng.normal(0.0, 0.01))
        rgb_u8 = cv2.convertScaleAbs(cv2.add(rgb, self.rgb_noise[oy : oy + h, ox : ox + w]), alpha=gain, beta=0.5)
        person = exact[..., 0] > 0
        dz = self.xs[box] * np.float32(plane[0]) + self.ys[box] * np.float32(plane[1]) + np.float32(plane[2])
        clean = layers.bg_depth_m.copy()
        clean[box] = np.where(person, exact[..., 0] + dz, clean[box])
        dropout = np.zeros((h, w), np.float32)
        dropout[box] = exact[..., 3]
        oy, ox = (int(v) for v in rng.integers(0, _MARGIN, 2))
        depth_mm = kinect_depth_mm(
            clean,
            dropout,
            float(layers.camera.K[0, 0]),
            self.depth_normal[oy : oy + h, ox : ox + w],
            self.depth_uniform[oy : oy + h, ox : ox + w],
        )
        return rgb_u8, depth_mm, exact, box, clean

    def frame(
        self, A: np.ndarray, plane: np.ndarray, t: float, view: str, T_base_head: np.ndarray, rng: np.random.Generator
    ) -> SimFrame:
        """Warp the person by A, put them in front of the room, add this frame's sensor noise, and
        warp the ground truth alike."""
        rgb_u8, depth_mm, exact, box, clean = self._sensed(A, plane, rng)
        camera = self.layers.camera
        h, w = self.layers.fg_alpha.shape
        mask = np.zeros((h, w), bool)
        mask[box] = exact[..., 1] >= 0
        orientation = np.full((h, w), np.nan, np.float32)
        o = exact[..., 1] + np.float32(np.arctan2(A[1, 0], A[0, 0]))  # rotation is < 0.1 rad
        np.subtract(o, np.float32(np.pi), out=o, where=o >= np.pi)
        np.add(o, np.float32(np.pi), out=o, where=o < 0)
        orientation[box] = np.where(mask[box], o, np.float32(np.nan))
        confidence = np.zeros((h, w), np.float32)
        confidence[box] = exact[..., 2]
        clean_mm = np.multiply(clean, np.float32(1000.0))  # in place from here: no more full-frame temporaries
        clean_mm += np.float32(0.5)
        return SimFrame(
            rgb=rgb_u8,
            depth_mm=depth_mm,
            depth_clean_mm=np.minimum(clean_mm, 65535, out=clean_mm).astype(np.uint16),
            hair_mask=mask,
            orientation=orientation,
            orientation_confidence=confidence,
            K=camera.K.copy(),
            T_base_cam=camera.T_base_cam.copy(),
            T_base_head=T_base_head,
            t=t,
            view=view,
        )
