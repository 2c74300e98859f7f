"""Rendering the still layers of one view: background, and the person (head + hair) with ground truth.

This is the expensive part (1-3 s) and is cached per view: the head and the room (HeadLayer) once,
the hair again only when it changes (a stroke). The live frame (live_frame.py) then only moves these layers
with the head and adds fresh sensor noise. Hair is rasterised at SUPERSAMPLE x resolution and
averaged down, so strands thinner than a pixel blend as in a real photograph.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from common.geometry import invert_pose

from .appearance import Appearance, background_image, camera_response
from .camera import Camera
from .hair_layer import HairLayer
from .hair_shading import shade_hair, shade_lambert
from .head import Head
from .head_paint import head_albedo
from .raymarch import HeadHits
from .strand_raster import rasterise
from .strands import Strands

SUPERSAMPLE = 2
ORIENTATION_SMOOTH_PX = 1.0  # ground truth is the strands' direction averaged at pixel scale


@dataclass
class ViewLayers:
    """Still layers of one view at camera resolution (H, W)."""

    camera: Camera
    fg_rgb: np.ndarray  # (H, W, 3) float32 camera output 0..1, premultiplied by fg_alpha
    fg_alpha: np.ndarray  # (H, W) float32 coverage of the person
    fg_depth_m: np.ndarray  # (H, W) float32 nearest surface of the person, inf elsewhere
    bg_rgb: np.ndarray  # (H, W, 3) float32 camera output 0..1
    bg_depth_m: np.ndarray  # (H, W) float32
    hair_mask: np.ndarray  # (H, W) bool
    orientation: np.ndarray  # (H, W) float32 radians in [0, pi), NaN off hair
    confidence: np.ndarray  # (H, W) float32 0..1
    dropout: np.ndarray  # (H, W) float32 chance the Kinect returns no depth (dark hair, grazing)


def _spine_normals(p: np.ndarray, scale: float) -> np.ndarray:
    """Cheap outward normals for shading hair: away from the axis through head and neck."""
    a, b = np.array([-0.012, 0.0, 0.02]) * scale, np.array([-0.02, 0.0, -0.30]) * scale
    h = np.clip(((p - a) @ (b - a)) / ((b - a) @ (b - a)), 0.0, 1.0)
    n = p - (a + h[..., None] * (b - a))
    return n / np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-9)


def _hair_vertex_rgb(
    strands: Strands, height_m: np.ndarray, layer: HairLayer, T_cam_head: np.ndarray, app: Appearance, scale: float
) -> np.ndarray:
    """Linear RGB (S, P, 3) of every strand vertex as seen from the camera."""
    pts = strands.points
    R = T_cam_head[:3, :3]
    tangent = np.gradient(pts, axis=1)
    tangent /= np.maximum(np.linalg.norm(tangent, axis=-1, keepdims=True), 1e-12)
    normal = _spine_normals(pts, scale)
    cam = pts @ R.T + T_cam_head[:3, 3]
    view = -cam / np.linalg.norm(cam, axis=-1, keepdims=True)
    along = np.linspace(0.0, 1.0, pts.shape[1])[None, :, None]
    albedo = strands.colour[:, None, :] * (0.9 + 0.25 * along)  # tips lighter
    # Hair deep in the local hair mass is shadowed by the hair above it.
    top = np.maximum(layer.thickness(pts.reshape(-1, 3)).reshape(height_m.shape), 0.002)
    occlusion = np.clip(height_m / top, 0.1, 1.0) ** 0.7
    rgb = shade_hair(
        (tangent @ R.T).reshape(-1, 3),
        (normal @ R.T).reshape(-1, 3),
        view.reshape(-1, 3),
        np.broadcast_to(albedo, pts.shape).reshape(-1, 3),
        occlusion.reshape(-1),
        app.light,
    )
    return rgb.reshape(pts.shape).astype(np.float32)


def _down(img: np.ndarray, f: int) -> np.ndarray:
    return cv2.resize(img, (img.shape[1] // f, img.shape[0] // f), interpolation=cv2.INTER_AREA)


@dataclass
class HeadLayer:
    """What does not change when the hair does, for one view: the shaded head and the room."""

    camera: Camera
    rgb_linear: np.ndarray  # (H, W, 3) float32, zero off the head
    hit: np.ndarray  # (H, W) bool
    depth_m: np.ndarray  # (H, W) float32, inf off the head
    scalp_cover: np.ndarray  # (H, W) float32, the hair's inner layer (head_paint.py)
    grazing: np.ndarray  # (H, W) float32, 1 where the surface is seen edge-on
    bg_linear: np.ndarray  # (H, W, 3) float32
    bg_depth_m: np.ndarray  # (H, W) float32


def render_head(
    head: Head, hits: HeadHits, hair_rgb: np.ndarray, camera: Camera, app: Appearance, T_base_head: np.ndarray
) -> HeadLayer:
    """Shade the traced head of one view and draw the room behind it."""
    h, w = camera.height, camera.width
    R = (invert_pose(camera.T_base_cam) @ T_base_head)[:3, :3]
    hit = hits.hit
    albedo, cover = head_albedo(head, hits.points_head[hit], app, hair_rgb)
    rgb = np.zeros((h, w, 3), np.float32)
    rgb[hit] = shade_lambert(hits.normals_head[hit] @ R.T, -hits.rays_head[hit] @ R.T, albedo, app.light)
    cover_1x = np.zeros((h, w), np.float32)
    cover_1x[hit] = cover
    grazing = np.zeros((h, w), np.float32)
    grazing[hit] = np.clip(1.0 - 4.0 * np.abs((hits.normals_head[hit] * hits.rays_head[hit]).sum(-1)), 0.0, 1.0)
    bg_linear, bg_depth = background_image(app, w, h)
    return HeadLayer(
        camera, rgb, hit, np.where(hit, hits.depth_m, np.inf).astype(np.float32), cover_1x, grazing, bg_linear, bg_depth
    )


def render_view(
    head_layer: HeadLayer,
    strands: Strands,
    height_m: np.ndarray,
    layer: HairLayer,
    app: Appearance,
    T_base_head: np.ndarray,
    head_scale: float,
    dropout_base: float,
) -> ViewLayers:
    """Render the still layers of one view (see ViewLayers) with the hair as it is now.
    `height_m` (S, P): strand vertex heights above the head; `dropout_base`: the hair's chance of
    missing Kinect depth."""
    f = SUPERSAMPLE
    camera, hit = head_layer.camera, head_layer.hit
    h, w = camera.height, camera.width
    T_cam_head = invert_pose(camera.T_base_cam) @ T_base_head
    # Hair: supersampled z-buffer against the head.
    cam = strands.points.reshape(-1, 3) @ T_cam_head[:3, :3].T + T_cam_head[:3, 3]
    z = cam[:, 2]
    px = (cam[:, :2] / np.maximum(z, 1e-6)[:, None]) * np.diag(camera.K)[:2] + camera.K[:2, 2]
    S, P = strands.points.shape[:2]
    vertex_rgb = _hair_vertex_rgb(strands, height_m, layer, T_cam_head, app, head_scale)
    occluder = cv2.resize(head_layer.depth_m, (w * f, h * f), interpolation=cv2.INTER_NEAREST)
    raster = rasterise(px.reshape(S, P, 2), z.reshape(S, P), vertex_rgb, occluder, f)
    is_hair = raster.segment >= 0
    head_up = cv2.resize(head_layer.rgb_linear, (w * f, h * f), interpolation=cv2.INTER_LINEAR)
    alpha_up = cv2.resize(hit.astype(np.float32), (w * f, h * f), interpolation=cv2.INTER_NEAREST)
    lin = np.where(is_hair[..., None], raster.colour, head_up)
    alpha = np.maximum(alpha_up, is_hair.astype(np.float32))
    fg_alpha = _down(alpha, f)
    fg_lin = _down(lin * alpha[..., None], f) / np.maximum(fg_alpha, 1e-6)[..., None]
    depth_hi = np.minimum(np.where(is_hair, raster.depth_m, np.inf), occluder)
    fg_depth = depth_hi.reshape(h, f, w, f).min(axis=(1, 3))
    # Ground-truth orientation: doubled angles of the visible segments, averaged down.
    d = np.diff(px.reshape(S, P, 2), axis=1).reshape(-1, 2)
    theta2 = 2.0 * np.arctan2(d[:, 1], d[:, 0])
    seg = np.where(is_hair, raster.segment, 0)
    c2 = _down(np.where(is_hair, np.cos(theta2)[seg], 0.0).astype(np.float32), f)
    s2 = _down(np.where(is_hair, np.sin(theta2)[seg], 0.0).astype(np.float32), f)
    coverage = _down(is_hair.astype(np.float32), f)
    hair_mask = (coverage >= 0.5) | ((head_layer.scalp_cover >= 0.5) & (coverage + fg_alpha > 0.5))
    orientation, confidence = _dense_orientation(c2, s2, coverage, hair_mask)
    dropout = np.maximum(head_layer.grazing, hair_mask * dropout_base)
    dropout = np.maximum(dropout, (coverage > 0) * (coverage < 0.75) * ~hit * 0.8)  # thin strands against the room
    return ViewLayers(
        camera=camera,
        fg_rgb=camera_response(fg_lin, app) * fg_alpha[..., None],
        fg_alpha=fg_alpha,
        fg_depth_m=fg_depth.astype(np.float32),
        bg_rgb=camera_response(head_layer.bg_linear, app),
        bg_depth_m=head_layer.bg_depth_m,
        hair_mask=hair_mask,
        orientation=orientation,
        confidence=confidence,
        dropout=dropout.astype(np.float32),
    )


def _dense_orientation(
    c2: np.ndarray, s2: np.ndarray, coverage: np.ndarray, mask: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Orientation (radians [0, pi), NaN off mask) and confidence from doubled-angle sums.

    Confidence is the agreement of the strand directions around a pixel (1 = all parallel) times
    how much of it is strand-covered; pixels of the hair's inner layer with no strand get a
    direction from strands further away and a low confidence."""
    blur = lambda a, s: cv2.GaussianBlur(a, (0, 0), s)  # noqa: E731
    c, s, wgt = blur(c2, ORIENTATION_SMOOTH_PX), blur(s2, ORIENTATION_SMOOTH_PX), blur(coverage, ORIENTATION_SMOOTH_PX)
    cw, sw, ww = blur(c2, 6.0), blur(s2, 6.0), blur(coverage, 6.0)
    near = wgt > 0.2
    c, s, total = np.where(near, c, cw), np.where(near, s, sw), np.where(near, wgt, ww)
    theta = (0.5 * np.arctan2(s, c)) % np.pi
    agreement = np.sqrt(c * c + s * s) / np.maximum(total, 1e-6)
    confidence = np.clip(agreement, 0.0, 1.0) * np.clip(wgt / 0.6, 0.0, 1.0)
    orientation = np.where(mask, theta, np.nan).astype(np.float32)
    return orientation, np.where(mask, confidence, 0.0).astype(np.float32)
