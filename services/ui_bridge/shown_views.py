"""What the page was shown: per frame sent, the hair mask drawn on it and the camera it came from.

A click names the frame it was made on; the bridge checks it against the mask that frame was shown
with (not a newer one), so "outside the hair" means outside what the person saw.
"""

from __future__ import annotations

import collections
from dataclasses import dataclass

import cv2
import numpy as np

KEEP_VIEWS = 60  # 2 s at 30 frames/s: a click arrives within milliseconds of the frame it names


@dataclass(frozen=True)
class ShownView:
    """One frame as sent to the page. mask is (H, W) uint8, 1 = hair, or None when no mask was shown."""

    frame_seq: int
    frame_stamp_ns: int
    width: int
    height: int
    mask: np.ndarray | None
    mask_frame_seq: int  # the frame the mask was computed on; -1 without a mask
    K: np.ndarray  # 3x3 intrinsics, pixels
    T_base_cam: np.ndarray  # 4x4, camera frame (OpenCV axes) to base frame


class ShownViews:
    """The last KEEP_VIEWS views, looked up by frame seq."""

    def __init__(self, keep: int = KEEP_VIEWS):
        self._views: collections.OrderedDict[int, ShownView] = collections.OrderedDict()
        self._keep = keep

    def add(self, view: ShownView) -> None:
        self._views[view.frame_seq] = view
        self._views.move_to_end(view.frame_seq)
        while len(self._views) > self._keep:
            self._views.popitem(last=False)

    def get(self, frame_seq: int) -> ShownView | None:
        return self._views.get(frame_seq)

    def latest(self) -> ShownView | None:
        return next(reversed(self._views.values()), None)


def start_point_refusal(view: ShownView | None, x: float, y: float) -> str | None:
    """Why (x, y) (pixels of `view`) cannot be a start point, in plain words; None when it can."""
    if view is None:
        return "That camera image is too old to pick on. Pick the point again on the live image."
    if not (0 <= x < view.width and 0 <= y < view.height):
        return "That point is outside the camera image."
    if view.mask is None:
        return "The hair has not been found in this image yet, so a start point cannot be picked. Is the segmenter running?"
    if not view.mask[int(y), int(x)]:
        return "That point is not on the hair. Pick a point inside the highlighted hair."
    return None


def hair_guide(mask: np.ndarray | None) -> dict | None:
    """Where the page's keyboard cursor and switch scanning start: the hair's deepest point and box.

    The deepest point (farthest from the mask's edge, found at quarter resolution for speed) is on
    the hair even for a crescent-shaped mask, where the centroid is not. Pixels: {"point": [x, y],
    "box": [x, y, w, h]}; None without hair."""
    if mask is None or not mask.any():
        return None
    small = cv2.resize(mask, (mask.shape[1] // 4, mask.shape[0] // 4), interpolation=cv2.INTER_NEAREST)
    if not small.any():
        ys, xs = np.nonzero(mask)
        point = [int(xs[0]), int(ys[0])]
    else:
        dist = cv2.distanceTransform(small, cv2.DIST_L2, 3)
        sy, sx = np.unravel_index(int(np.argmax(dist)), dist.shape)
        point = [int(sx * 4 + 2), int(sy * 4 + 2)]
    return {"point": point, "box": [int(v) for v in cv2.boundingRect(mask)]}
