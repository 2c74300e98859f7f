"""The face in a frame: the pixels whose depth puts them on the person's face, published with the
hair mask so that the planner refuses start points there and ends paths at it, whatever the hair
mask says (a network that marks a face as hair included).

The face is `common.jaco.limits.FaceKeepOut` around the head centre the segmenter knows (the
configured [safety] head, or with `follow_head` its own latest head estimate): the same region
the trajectory service and the driver keep every comb pose out of. Here it is seen through the
depth: a pixel is face when its 3D point lies in that region grown by `margin_m`, or in the same
region widened to `skin_half_angle_deg` and raised by `skin_above_m` (the cheeks back to the ears,
the forehead up to the hairline, which a comb on the hair beside them may pass but no path should
reach) where the hair mask says it is not hair. (A colour model of this frame's skin against its
hair, to find cheeks that the mask takes for hair, was tried: on simulated brown hair it took a
third more of the hair beside the face as skin, so it is not used.) Depth has
holes (dark skin or hair returns little infrared, grazing cheeks none), so the region is closed
over `close_px`, its holes filled and grown into the pixels without depth beside it. Only the pixels of the region's box in the image are back
projected (a box around a face 0.8 m away is about 150 x 200 pixels), every second one.
"""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np

from common.geometry import back_project, project, to_base
from common.jaco.limits import FaceKeepOut


def face_box(face: FaceKeepOut, K: np.ndarray, T_base_cam: np.ndarray, shape: tuple[int, int],
             margin_m: float) -> tuple[int, int, int, int] | None:
    """(x0, y0, x1, y1) pixels, end exclusive, of the image box around the face region (grown by
    `margin_m`) in an image of `shape` (H, W); None when it lies outside the image or behind the camera."""
    r = face.reach_m + margin_m
    corners = np.array([[x, y, z] for x in (-r, r) for y in (-r, r)
                        for z in (face.bottom_m - margin_m, face.top_m + margin_m)]) + face.centre
    pixels, z = project(corners, K, T_base_cam)
    if np.any(z <= 0.05):  # the camera is inside or beside the region: take the whole image
        return 0, 0, shape[1], shape[0]
    x0, y0 = np.floor(pixels.min(axis=0)).astype(int)
    x1, y1 = np.ceil(pixels.max(axis=0)).astype(int) + 1
    x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, shape[1]), min(y1, shape[0])
    return (x0, y0, x1, y1) if x0 < x1 and y0 < y1 else None


def face_region(depth_mm: np.ndarray, K: np.ndarray, T_base_cam: np.ndarray, face: FaceKeepOut,
                hair: np.ndarray | None = None, margin_m: float = 0.01, skin_half_angle_deg: float = 85.0,
                skin_above_m: float = 0.012, close_px: int = 9, stride: int = 2) -> np.ndarray:
    """(H, W) bool: the pixels on the face. depth_mm uint16 (0 = none), K 3x3, T_base_cam 4x4,
    hair (H, W) bool the hair mask (None: the keep-out's part alone). Depth is
    read at every `stride`-th pixel of each axis (2: 1-2 ms a frame instead of 4-8)."""
    out = np.zeros(depth_mm.shape, dtype=bool)
    # the skin around the keep-out: back to the ears and up to the hairline (front: 1.2 cm above its top)
    wide = replace(face, half_angle_deg=max(face.half_angle_deg, skin_half_angle_deg), top_m=face.top_m + skin_above_m)
    box = face_box(wide, K, T_base_cam, depth_mm.shape, margin_m)
    if box is None:
        return out
    x0, y0, x1, y1 = box
    depth = depth_mm[y0:y1:stride, x0:x1:stride]  # every stride-th pixel: the face is smooth
    ys, xs = np.nonzero(depth)
    if len(xs) == 0:
        return out
    pixels = np.stack([xs * stride + x0, ys * stride + y0], axis=1)
    points = to_base(back_project(pixels.astype(np.float64), depth[ys, xs] * 0.001, K), T_base_cam)
    inside = face.intrusion(points) > -margin_m
    if hair is not None:
        inside |= (wide.intrusion(points) > -margin_m) & ~hair[pixels[:, 1], pixels[:, 0]]
    found = np.zeros(depth.shape, dtype=np.uint8)
    found[ys[inside], xs[inside]] = 1
    if close_px > 1:
        size = max(3, close_px // stride | 1)
        found = cv2.morphologyEx(found, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size)))
    found = _holes_filled(found).astype(np.uint8)
    # Pixels with no depth next to the region may be face too (a dark or grazing cheek): grow into them.
    unseen = (depth == 0).astype(np.uint8)
    found |= cv2.dilate(found, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))) & unseen
    if stride > 1:  # a pixel between two read ones may be face: grow by one read pixel
        found = cv2.dilate(found, np.ones((3, 3), np.uint8))
    out[y0:y1, x0:x1] = cv2.resize(found, None, fx=stride, fy=stride, interpolation=cv2.INTER_NEAREST)[:y1 - y0, :x1 - x0] > 0
    return out


def _holes_filled(mask: np.ndarray) -> np.ndarray:
    """mask (uint8 0/1) with every hole (background not reachable from the border) filled, as bool."""
    background = np.pad(1 - mask, 1, constant_values=1)
    flood = background.copy()
    cv2.floodFill(flood, None, (0, 0), 2)
    return (mask > 0) | (flood[1:-1, 1:-1] == 1)
