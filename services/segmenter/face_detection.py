"""Faces found in a colour image, for images without depth (a photograph through `hairbot
segment`): there the face region of face_region.py cannot be seen, and the network alone takes
real faces for hair. The middle of each face found is not hair, whatever the network says.

The detector is the frontal-face LBP cascade that ships with scikit-image (trained by OpenCV's
authors; read from scikit-image's data folder, nothing is downloaded). It finds frontal and
near-frontal faces; turned heads, profiles and faces under a hand are missed, and then nothing is
changed. Without scikit-image installed, no faces are found (`available()` says so).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np


@dataclass(frozen=True)
class Face:
    """A detection's square box, pixels: left x, top y, side."""

    x: int
    y: int
    side: int

    def middle(self, shape: tuple[int, int], grow: float = 1.0) -> np.ndarray:
        """(H, W) bool: the skin of the face, from the brows to the chin and cheek to cheek, as an
        ellipse in the box's frame (its axes x `grow`). On the two package portraits the cascade's box runs from about
        the brows (0.1 side below its top) to the mouth; the chin lies 1.1 sides below its top."""
        out = np.zeros(shape, np.uint8)
        centre = (round(self.x + self.side / 2), round(self.y + 0.62 * self.side))
        axes = (round(0.42 * grow * self.side), round(0.5 * grow * self.side))
        cv2.ellipse(out, centre, axes, 0.0, 0.0, 360.0, 1, -1)
        return out > 0


@lru_cache(maxsize=1)
def _cascade():
    try:
        from skimage.data import lbp_frontal_face_cascade_filename
        from skimage.feature import Cascade
    except ImportError:
        return None
    return Cascade(lbp_frontal_face_cascade_filename())


def available() -> bool:
    return _cascade() is not None


def detect_faces(rgb: np.ndarray, min_side_px: int = 40) -> list[Face]:
    """The faces in a colour image (H, W, 3) uint8, largest first; the detections of one face (a
    box centred in a larger one) averaged. Empty without scikit-image."""
    cascade = _cascade()
    if cascade is None:
        return []
    h, w = rgb.shape[:2]
    side = min(h, w)
    found = cascade.detect_multi_scale(img=rgb, scale_factor=1.2, step_ratio=1, min_size=(min_side_px, min_side_px),
                                       max_size=(side, side))
    faces = sorted((Face(int(d["c"]), int(d["r"]), int(d["width"])) for d in found), key=lambda f: -f.side)
    groups: list[list[Face]] = []
    for face in faces:  # a box centred in a larger one is the same face: its boxes are averaged
        cx, cy = face.x + face.side / 2, face.y + face.side / 2
        group = next((g for g in groups if g[0].x <= cx <= g[0].x + g[0].side and g[0].y <= cy <= g[0].y + g[0].side), None)
        if group is None:
            groups.append([face])
        else:
            group.append(face)
    return [Face(round(np.mean([f.x for f in g])), round(np.mean([f.y for f in g])), round(np.mean([f.side for f in g])))
            for g in groups]
