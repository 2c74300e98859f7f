"""Frame sources behind one small interface, chosen by `[camera_kinect] source` (main.open_source).

A source yields `Capture`s (colour, registered depth, intrinsics, camera-to-base transform). The
hardware source imports its library only when chosen; the simulated one is the default.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


@dataclass
class Capture:
    rgb: np.ndarray  # (H, W, 3) uint8
    depth_mm: np.ndarray  # (H, W) uint16, registered to rgb, 0 = no reading
    K: np.ndarray  # (3, 3)
    T_base_cam: np.ndarray  # (4, 4)


class FrameSource(Protocol):
    name: str  # the RgbdFrame.source value
    rate_hz: float  # the rate it produces frames at

    def read(self, t: float) -> Capture | None:
        """The frame at Unix time t (s); None when the source has ended."""

    def close(self) -> None: ...
