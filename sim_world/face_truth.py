"""Where the face (and the clothes) really are in a simulated frame: the ground truth that the
segmenter's face region, the planner's refusals and the keep-outs are judged against, and that
training uses to vary the skin and the clothes.

A pixel is face when the scene point its exact depth gives lies on the head's skin (within
`on_skin_m` of the head and neck surface, nearer it than the torso), below the hairline, in front
of the ears (azimuth within `half_angle_deg` of the nose, in the head frame) and above the jaw's
underside, and the hair does not cover it. These come from the simulated head itself (its pose,
size and hairline: head.py), not from the keep-out the system uses.
"""

from __future__ import annotations

import numpy as np

from .head import CLOTH, SKIN, Head
from .sim_frame import SimFrame


def _head_points(frame: SimFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows, columns and head-frame points (N, 3) of the pixels with an exact depth."""
    ys, xs = np.nonzero(frame.depth_clean_mm)
    z = frame.depth_clean_mm[ys, xs] * 0.001
    K = frame.K
    cam = np.stack([(xs - K[0, 2]) / K[0, 0] * z, (ys - K[1, 2]) / K[1, 1] * z, z], axis=1)
    T_head_cam = np.linalg.inv(frame.T_base_head) @ frame.T_base_cam
    return ys, xs, cam @ T_head_cam[:3, :3].T + T_head_cam[:3, 3]


def face_truth(head: Head, frame: SimFrame, on_skin_m: float = 0.004, half_angle_deg: float = 80.0,
               jaw_bottom_m: float = -0.14) -> np.ndarray:
    """(H, W) bool: the face's pixels in `frame`, a frame of `head` (its T_base_head is the head's pose then)."""
    ys, xs, p = _head_points(frame)
    s = head.params.scale
    near = np.abs(head.scalp_sdf(p)) < on_skin_m
    face = near & (head.material(p) == SKIN) & (head.above_hairline_m(p) < 0.0)
    face &= np.abs(np.degrees(np.arctan2(p[:, 1], p[:, 0]))) < half_angle_deg
    face &= p[:, 2] > jaw_bottom_m * s
    out = np.zeros(frame.depth_clean_mm.shape, dtype=bool)
    out[ys[face], xs[face]] = True
    return out & ~frame.hair_mask


def clothes_truth(head: Head, frame: SimFrame, on_body_m: float = 0.01) -> np.ndarray:
    """(H, W) bool: the clothes' pixels (the torso's surface, head.py's CLOTH) not covered by hair."""
    ys, xs, p = _head_points(frame)
    cloth = (np.abs(head.sdf(p)) < on_body_m) & (head.material(p) == CLOTH)
    out = np.zeros(frame.depth_clean_mm.shape, dtype=bool)
    out[ys[cloth], xs[cloth]] = True
    return out & ~frame.hair_mask
