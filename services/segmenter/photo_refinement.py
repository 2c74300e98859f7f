"""The hair of a photograph (no depth) around a face found in it: the network's surest hair pixels
grown along the image's own colours and edges by GrabCut (OpenCV's graph cut with colour
mixtures), within the places a portrait's hair can be.

Without depth there is nothing to tell the person from the room, and the network, trained on
simulated people, finds real hair only in part (on the package astronaut its probability over the
hair had a median of 0.15). A face found (face_detection.py) says where the head is:

- hair may lie only in a box around the face, from `above` face sides above the face box to
  `below` sides under it and `beside` sides either side;
- the middle of every face, and the neck under the chin (the box's middle `neck_width` wide, from
  the chin down), are not hair; nor is the face's edge (its middle grown by `edge`) where the
  network does not call a pixel likely hair: there pale skin and light hair look alike, and the
  growth spilt over Grace Hopper's temple (5.1 % of her face, 1.2 % with this rule; chosen, 1.1
  over 1.2, with the two package portraits in view);
- the network's pixels over `sure` are hair, over `likely` probably hair, the rest of the box
  probably not; GrabCut decides the probable ones from the colours of the sure ones.

With no face found, or no pixel the network calls likely hair near it, the usual mask stands.
About 0.7-1.2 s a photograph on one core: for single images (`hairbot segment`), not the stream.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from services.segmenter.face_detection import Face


@dataclass(frozen=True)
class PhotoSettings:
    above: float = 0.8  # face sides above the face box
    below: float = 2.2  # face sides below its top
    beside: float = 0.6  # face sides either side of it
    neck_width: float = 0.7  # face sides: the neck's width under the chin
    chin: float = 1.05  # face sides below the box's top: where the neck begins
    edge: float = 1.1  # the face's middle grown by this: its edge, not hair unless likely
    sure: float = 0.6
    likely: float = 0.25
    iterations: int = 4


def refine_photo(rgb: np.ndarray, probability: np.ndarray, faces: Sequence[Face],
                 settings: PhotoSettings = PhotoSettings()) -> np.ndarray | None:
    """(H, W) bool hair of a photograph rgb (H, W, 3) uint8 with the network's probability (H, W)
    and the faces found in it (largest first); None when there is no face or no likely hair by it."""
    if not faces:
        return None
    h, w = probability.shape
    s = settings
    face = faces[0]
    side = face.side
    labels = np.full((h, w), cv2.GC_BGD, np.uint8)
    x0, x1 = max(0, round(face.x - s.beside * side)), min(w, round(face.x + (1 + s.beside) * side))
    y0, y1 = max(0, round(face.y - s.above * side)), min(h, round(face.y + s.below * side))
    region = np.zeros((h, w), bool)
    region[y0:y1, x0:x1] = True
    labels[region] = cv2.GC_PR_BGD
    labels[region & (probability > s.likely)] = cv2.GC_PR_FGD
    labels[region & (probability > s.sure)] = cv2.GC_FGD
    labels[face.middle((h, w), s.edge) & (probability <= s.likely)] = cv2.GC_BGD
    for other in faces:
        labels[other.middle((h, w))] = cv2.GC_BGD
    centre = face.x + side / 2
    labels[round(face.y + s.chin * side):y1, max(0, round(centre - s.neck_width / 2 * side)):round(centre + s.neck_width / 2 * side)] = cv2.GC_BGD
    if not np.any((labels == cv2.GC_FGD) | (labels == cv2.GC_PR_FGD)):
        return None
    bgd, fgd = np.zeros((1, 65)), np.zeros((1, 65))
    cv2.grabCut(np.ascontiguousarray(rgb[..., ::-1]), labels, None, bgd, fgd, s.iterations, cv2.GC_INIT_WITH_MASK)
    return (labels == cv2.GC_FGD) | (labels == cv2.GC_PR_FGD)
