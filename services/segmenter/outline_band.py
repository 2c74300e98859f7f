"""The outline band: full-resolution work only where the network's probability is undecided.

The guided upsampling and the outline refiner change the hair probability only near the hair's
outline; inside the hair and away from it the network's probability, brought up bilinearly, is
already near 1 or 0 and stays on its side of 0.5. So the box is cut into square tiles and both run
only in the tiles holding a bilinear probability between `undecided` and 1 - `undecided`, each
tile inside a window `halo_px` wider on every side (a convolution's view reaches that far). On the
held-out test split that was ~16 % of the box (16 px tiles, undecided 0.1), and the IoU was that of
running both on the whole box (0.9436 against 0.9435).

`Windows` is the one way full-resolution stages see pixels, the whole box included (one window).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.lib.stride_tricks import sliding_window_view


@dataclass(frozen=True)
class BandSettings:
    """tile_px: side of a tile. undecided: a tile is in the band if a bilinear probability in it
    lies in (undecided, 1 - undecided)."""

    tile_px: int = 16
    undecided: float = 0.1

    def __post_init__(self) -> None:
        if self.tile_px < 1 or not 0.0 < self.undecided < 0.5:
            raise ValueError(f"tile_px must be >= 1 and undecided in (0, 0.5), got {self.tile_px}, {self.undecided}")


@dataclass(frozen=True)
class Windows:
    """N square windows of side S over a box of `box_shape` (H, W): each window's pixel rows `ys`
    (N, S) and columns `xs` (N, S), clamped to the box (its edge pixels repeat beyond it). The
    windows' centres, `halo` pixels in from each side, are the tiles whose values they give."""

    box_shape: tuple[int, int]
    ys: np.ndarray
    xs: np.ndarray
    halo: int
    tile_rows: np.ndarray  # (N,) tile index of each window (tiles of side S - 2 halo)
    tile_cols: np.ndarray

    @classmethod
    def whole(cls, box_shape: tuple[int, int]) -> Windows:
        """The whole box as one window (it need not be square: ys and xs then differ in length)."""
        height, width = box_shape
        return cls(box_shape, np.arange(height)[None], np.arange(width)[None], 0, np.zeros(1, int), np.zeros(1, int))

    @classmethod
    def band(cls, bilinear: np.ndarray, settings: BandSettings, halo: int) -> Windows:
        """The windows of the tiles of `bilinear` (H, W), the box's probability brought up
        bilinearly, that hold an undecided probability (none: N = 0)."""
        height, width = bilinear.shape
        tile = settings.tile_px
        rows, cols = -(-height // tile), -(-width // tile)
        undecided = ((bilinear > settings.undecided) & (bilinear < 1.0 - settings.undecided)).astype(np.uint8)
        padded = np.zeros((rows * tile, cols * tile), np.uint8)
        padded[:height, :width] = undecided
        tile_rows, tile_cols = np.nonzero(padded.reshape(rows, tile, cols, tile).max(axis=(1, 3)))
        span = np.arange(-halo, tile + halo)
        ys = np.clip(tile_rows[:, None] * tile + span, 0, height - 1)
        xs = np.clip(tile_cols[:, None] * tile + span, 0, width - 1)
        return cls((height, width), ys, xs, halo, tile_rows, tile_cols)

    def __len__(self) -> int:
        return len(self.ys)

    def take(self, image: np.ndarray) -> np.ndarray:
        """The windows' pixels of a box-sized image (H, W, ...): (N, S, S, ...)."""
        if len(self) == 1 and self.ys.shape[1] == self.box_shape[0] and self.xs.shape[1] == self.box_shape[1]:
            return image[None]  # the whole box: no copy
        height, width = self.box_shape
        side, halo = self.ys.shape[1], self.halo
        tile = side - 2 * halo
        # The box with its edge repeated out to whole tiles and a halo; then each window is a
        # block of it, cut by strides (3.6x faster than indexing pixel by pixel).
        rim = ((halo, -(-height // tile) * tile - height + halo), (halo, -(-width // tile) * tile - width + halo))
        padded = np.pad(image, rim + ((0, 0),) * (image.ndim - 2), mode="edge")
        blocks = sliding_window_view(padded, (side, side), axis=(0, 1))[::tile, ::tile][self.tile_rows, self.tile_cols]
        return np.ascontiguousarray(np.moveaxis(blocks, (-2, -1), (1, 2)))  # (N, ..., S, S) -> (N, S, S, ...)

    def resample(self, small: np.ndarray) -> np.ndarray:
        """A coarse map of the box (h, w) or (h, w, C) float32, bilinearly at the windows' pixels:
        (N, S, S) or (N, S, S, C), as cv2.resize to (H, W) would give (to 1/32 of a coarse pixel)."""
        height, width = self.box_shape
        h, w = small.shape[:2]
        n, side_y, side_x = len(self), self.ys.shape[1], self.xs.shape[1]
        if n == 0:
            return np.zeros((0, side_y, side_x) + small.shape[2:], np.float32)
        map_y = ((self.ys + 0.5) * (h / height) - 0.5).astype(np.float32)
        map_x = ((self.xs + 0.5) * (w / width) - 0.5).astype(np.float32)
        map_y = np.broadcast_to(map_y[:, :, None], (n, side_y, side_x)).reshape(n * side_y, side_x)
        map_x = np.broadcast_to(map_x[:, None, :], (n, side_y, side_x)).reshape(n * side_y, side_x)
        out = cv2.remap(small, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        return out.reshape((n, side_y, side_x) + small.shape[2:])

    def paste(self, box: np.ndarray, centres: np.ndarray) -> None:
        """Write the windows' centres (N, T, T), T = S - 2 halo (the tiles; the whole box for
        `whole`), into the box-sized `box` (H, W)."""
        if len(self) == 0:
            return
        height, width = self.box_shape
        if self.halo == 0 and len(self) == 1 and centres.shape[1:] == (height, width):
            box[...] = centres[0]
            return
        tile = self.ys.shape[1] - 2 * self.halo
        if centres.shape[1:] != (tile, tile):
            raise ValueError(f"expected the windows' centres ({len(self)}, {tile}, {tile}), got {centres.shape}")
        rows, cols = -(-height // tile), -(-width // tile)
        padded = np.zeros((rows * tile, cols * tile), box.dtype)
        padded[:height, :width] = box
        padded.reshape(rows, tile, cols, tile)[self.tile_rows, :, self.tile_cols, :] = centres
        box[...] = padded[:height, :width]
