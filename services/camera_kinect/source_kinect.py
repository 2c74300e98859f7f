"""A real Kinect v1 through libfreenect's Python binding (the `[kinect]` extra).

Colour is 640x480 RGB; depth is requested as DEPTH_REGISTERED: millimetres, already registered
to the colour image by libfreenect, which is what the rest of the system expects.
"""

from __future__ import annotations

import numpy as np

from common.errors import HardwareUnavailable
from services.camera_kinect.calibration import Calibration
from services.camera_kinect.sources import Capture

INSTALL = ("install libfreenect and its Python binding: `apt-get install libfreenect-dev libusb-1.0-0-dev` "
           "then `pip install -e .[kinect]`")


class KinectSource:
    name = "kinect"

    def __init__(self, calibration: Calibration, device_index: int, rate_hz: float):
        try:
            import freenect  # noqa: PLC0415 - only when this source is chosen
        except ImportError as exc:
            raise HardwareUnavailable(f"the kinect source needs the freenect module ({exc}); {INSTALL}") from None
        self._fn, self.calibration, self.index, self.rate_hz = freenect, calibration, device_index, rate_hz
        if self._grab() is None:
            raise HardwareUnavailable(
                f"no Kinect v1 answered at index {device_index}: check the USB cable and power supply, "
                "that the device shows in `lsusb` (045e:02ae), and that this user may open it (udev rules)")

    def _grab(self) -> Capture | None:
        video = self._fn.sync_get_video(self.index, self._fn.VIDEO_RGB)
        depth = self._fn.sync_get_depth(self.index, self._fn.DEPTH_REGISTERED)
        if video is None or depth is None:
            return None
        rgb, depth_mm = np.ascontiguousarray(video[0], dtype=np.uint8), np.ascontiguousarray(depth[0], dtype=np.uint16)
        return Capture(rgb, depth_mm, self.calibration.K, self.calibration.T_base_cam)

    def read(self, t: float) -> Capture | None:
        return self._grab()

    def close(self) -> None:
        self._fn.sync_stop()
