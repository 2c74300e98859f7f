"""A real Kinect v1 through libfreenect's Python binding (the `[kinect]` extra).

Colour is 640x480 RGB. Depth mode "registered" (the default) asks libfreenect for DEPTH_REGISTERED:
millimetres, registered to the colour image with the device's own calibration, which is what the
rest of the system expects. Mode "raw11" takes the 11-bit disparity codes and converts them
(kinect_depth.py), unregistered (the IR camera sits ~2.5 cm beside the colour one): for fakenect
dumps, which replay only that mode.
"""

from __future__ import annotations

import numpy as np

from common.errors import HardwareUnavailable
from services.camera_kinect.calibration import Calibration
from services.camera_kinect.kinect_depth import raw11_to_mm
from services.camera_kinect.sources import Capture

INSTALL = ("install libfreenect and its Python binding: `apt-get install libfreenect-dev libusb-1.0-0-dev` "
           "then `pip install -e .[kinect]`")


class KinectSource:
    name = "kinect"

    def __init__(self, calibration: Calibration, device_index: int, rate_hz: float, depth_mode: str = "registered"):
        try:
            import freenect  # noqa: PLC0415 - only when this source is chosen
        except ImportError as exc:
            raise HardwareUnavailable(f"the kinect source needs the freenect module ({exc}); {INSTALL}") from None
        self._fn, self.calibration, self.index, self.rate_hz = freenect, calibration, device_index, rate_hz
        self._raw = depth_mode == "raw11"
        self._depth_format = freenect.DEPTH_11BIT if self._raw else freenect.DEPTH_REGISTERED
        if self._grab() is None:
            raise HardwareUnavailable(
                f"no Kinect v1 answered at index {device_index}: check the USB cable and power supply, "
                "that the device shows in `lsusb` (045e:02ae), and that this user may open it (udev rules)")

    def _grab(self) -> Capture | None:
        video = self._fn.sync_get_video(self.index, self._fn.VIDEO_RGB)
        depth = self._fn.sync_get_depth(self.index, self._depth_format)
        if video is None or depth is None:
            return None
        rgb = np.ascontiguousarray(video[0], dtype=np.uint8)
        depth_mm = raw11_to_mm(depth[0]) if self._raw else np.ascontiguousarray(depth[0], dtype=np.uint16)
        return Capture(rgb, depth_mm, self.calibration.K, self.calibration.T_base_cam)

    def read(self, t: float) -> Capture | None:
        return self._grab()

    def close(self) -> None:
        self._fn.sync_stop()
