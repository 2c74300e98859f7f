"""Kinect v1 raw 11-bit disparity <-> millimetres.

The device reports depth as an 11-bit disparity code; 2047 means no reading. The usual first-order
model of the Kinect v1's depth response (OpenKinect's calibration fit) is
    depth_m = 1 / (raw * -0.0030711016 + 3.3309495161),
valid for raw codes up to ~1084 (beyond that the denominator reaches zero). libfreenect applies the
device's own calibration when asked for DEPTH_REGISTERED; this model serves raw-11-bit sources
(fakenect replays only that mode).
"""

from __future__ import annotations

import numpy as np

A, B = -0.0030711016, 3.3309495161
NO_READING = 2047
MAX_RAW = 1083  # the last code with a positive depth under the model (~10.5 m)


def raw11_to_mm(raw: np.ndarray) -> np.ndarray:
    raw = np.asarray(raw, dtype=np.float64)
    valid = (raw < MAX_RAW + 1) & (raw >= 0)
    with np.errstate(divide="ignore"):
        mm = np.where(valid, 1000.0 / (raw * A + B), 0.0)
    return np.clip(np.rint(mm), 0, 65535).astype(np.uint16)


def mm_to_raw11(mm: np.ndarray) -> np.ndarray:
    mm = np.asarray(mm, dtype=np.float64)
    with np.errstate(divide="ignore"):
        raw = np.where(mm > 0, (1000.0 / np.maximum(mm, 1e-9) - B) / A, NO_READING)
    raw = np.rint(raw)
    raw[(raw < 0) | (raw > MAX_RAW)] = NO_READING
    return raw.astype(np.uint16)
