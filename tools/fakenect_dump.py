"""Writes frames as a fakenect dump, so the real `kinect` source can run with no Kinect attached.

Debian's libfreenect ships fakenect: a drop-in libfreenect that replays a folder written by its
`record` tool through the same API. Point LD_LIBRARY_PATH at its folder
(/usr/lib/<arch>/fakenect) and FAKENECT_PATH at a dump, and `freenect.sync_get_video/_depth` return
the dump's frames. The layout (README.fakenect): INDEX.txt lists files named TYPE-TIME-TIMESTAMP.ext
in playback order; `r` files are a one-line PPM header plus raw RGB, `d` files a one-line PGM header
plus the raw depth buffer as the library hands it out: 11-bit disparity codes as little-endian uint16
(fakenect replays only DEPTH_11BIT, so use the kinect source's `kinect_depth = "raw11"`).
TIME (s) paces the playback.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterable

import numpy as np

from services.camera_kinect.kinect_depth import mm_to_raw11


def write_fakenect_dump(frames: Iterable[tuple[np.ndarray, np.ndarray]], out_dir: str | Path, rate_hz: float = 30.0) -> int:
    """Write (rgb (480, 640, 3) uint8, depth_mm (480, 640) uint16) pairs; returns how many."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = []
    count = 0
    for i, (rgb, depth_mm) in enumerate(frames):
        h, w = depth_mm.shape
        if rgb.shape != (h, w, 3) or rgb.dtype != np.uint8 or depth_mm.dtype != np.uint16:
            raise ValueError("frames must be (H, W, 3) uint8 colour with (H, W) uint16 depth")
        t = 1.0 + i / rate_hz
        stamp = i * int(90_000 / rate_hz)  # the Kinect's 90 kHz frame clock
        for kind, ext, header, data in (("d", "pgm", f"P5 {w} {h} 2047\n", mm_to_raw11(depth_mm).astype("<u2")),
                                        ("r", "ppm", f"P6 {w} {h} 255\n", rgb)):
            name = f"{kind}-{t:.6f}-{stamp}.{ext}"
            (out / name).write_bytes(header.encode() + np.ascontiguousarray(data).tobytes())
            names.append(name)
        count += 1
    (out / "INDEX.txt").write_text("\n".join(names) + "\n")
    return count
