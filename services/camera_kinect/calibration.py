"""Camera calibration file: intrinsics and the camera-to-robot-base transform.

JSON, the same layout `hairbot sim render` writes as camera.json:
    {"K": [[fx, 0, cx], [0, fy, cy], [0, 0, 1]], "T_base_cam": [[...4x4...]], "width": 640, "height": 480}
`T_base_cam` maps points in the camera frame (OpenCV axes: x right, y down, z forward, metres) to the
robot base frame (z up). For a real Kinect, measure it with a hand-eye calibration of your choice.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from common.errors import ConfigError


@dataclass
class Calibration:
    K: np.ndarray
    T_base_cam: np.ndarray


def load_calibration(path: str | Path) -> Calibration:
    p = Path(path)
    try:
        data = json.loads(p.read_text())
        K, T = np.asarray(data["K"], dtype=float), np.asarray(data["T_base_cam"], dtype=float)
    except FileNotFoundError:
        raise ConfigError(f"[camera_kinect] calibration file {p} does not exist") from None
    except (ValueError, KeyError, TypeError) as exc:
        raise ConfigError(f"[camera_kinect] calibration {p}: needs K (3x3) and T_base_cam (4x4): {exc}") from None
    if K.shape != (3, 3) or T.shape != (4, 4) or not (np.isfinite(K).all() and np.isfinite(T).all()):
        raise ConfigError(f"[camera_kinect] calibration {p}: K must be 3x3 and T_base_cam 4x4, finite")
    R = T[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-3) or not np.allclose(T[3], [0, 0, 0, 1]):
        raise ConfigError(f"[camera_kinect] calibration {p}: T_base_cam is not a rigid transform")
    return Calibration(K, T)
