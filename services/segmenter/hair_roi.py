"""The region of interest: the box of the frame that the network looks at.

At the Kinect's working distance the hair spans about a quarter of the frame's width. Squeezing
the whole 640x480 frame into the network's 192x144 input leaves about 45 network pixels across the
hair, too few for its edges and strand tips: downsampling the true masks of the held-out sim set to
192x144 and back alone caps IoU at 0.946. A box around the hair with a margin, resized to the same
input, gives the network two to three times the detail at the same cost.

The box comes from the previous frame's mask in a stream, or from a first coarse pass over the
whole frame (segment.py). It keeps the network's aspect ratio, is never smaller than the network's
input (no upsampling of the camera image), and lies inside the frame.

Sizes are (width, height) in pixels; masks bool (H, W); images (H, W, ...).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

Size = tuple[int, int]  # (width, height)
# The margin of the box the segmenter crops, x the hair's size, for weights trained on boxes.
# Training drew margins of 0.5-1.8 x its own --roi-margin (0.25 for the shipped weights); the
# tighter the box, the more network pixels the hair gets. With the shipped weights the held-out
# val split scored IoU 0.940 with margins 0.10-0.20 and 0.937 with the training's 0.25.
BOX_MARGIN = 0.15


@dataclass(frozen=True)
class RoiBox:
    """Pixel box [x, x + width) x [y, y + height) of the frame."""

    x: int
    y: int
    width: int
    height: int

    @classmethod
    def whole(cls, shape: tuple[int, ...]) -> RoiBox:
        return cls(0, 0, int(shape[1]), int(shape[0]))

    @property
    def slices(self) -> tuple[slice, slice]:
        return slice(self.y, self.y + self.height), slice(self.x, self.x + self.width)


def box_around(mask: np.ndarray, input_size: Size, margin: float) -> RoiBox | None:
    """The box around the mask's pixels, `margin` x its size added on every side, grown to the
    aspect of `input_size` and at least that big, shifted (then clipped) into the frame.
    None when the mask is empty."""
    if margin < 0.0:
        raise ValueError(f"margin must be >= 0, got {margin}")
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(mask.any(axis=0))
    frame_h, frame_w = mask.shape
    in_w, in_h = input_size
    centre_x = (cols[0] + cols[-1] + 1) / 2.0
    centre_y = (rows[0] + rows[-1] + 1) / 2.0
    width = (cols[-1] + 1 - cols[0]) * (1.0 + 2.0 * margin)
    height = (rows[-1] + 1 - rows[0]) * (1.0 + 2.0 * margin)
    aspect = in_w / in_h
    width = max(width, height * aspect, float(in_w))
    height = width / aspect
    width, height = min(int(round(width)), frame_w), min(int(round(height)), frame_h)
    x = int(round(np.clip(centre_x - width / 2.0, 0, frame_w - width)))
    y = int(round(np.clip(centre_y - height / 2.0, 0, frame_h - height)))
    return RoiBox(x, y, width, height)


def crop_to_input(image: np.ndarray, box: RoiBox, input_size: Size) -> np.ndarray:
    """The box's pixels resized to the network's input (area averaging: it only shrinks)."""
    return cv2.resize(image[box.slices], input_size, interpolation=cv2.INTER_AREA)


def paste_probability(small: np.ndarray, box: RoiBox, shape: tuple[int, ...]) -> np.ndarray:
    """The network's probability (input size) upsampled into its box of a frame of `shape`;
    zero outside the box. float32 (H, W)."""
    out = np.zeros(shape[:2], dtype=np.float32)
    out[box.slices] = cv2.resize(small, (box.width, box.height), interpolation=cv2.INTER_LINEAR)
    return out
