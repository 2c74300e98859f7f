"""Replays the camera/rgbd frames of an MCAP recording (`hairbot record`) as a live camera."""

from __future__ import annotations

from pathlib import Path

from common.errors import ConfigError, MessageError
from common.messages import RgbdFrame
from common.recording import read_recording
from services.camera_kinect.sources import Capture


class ReplaySource:
    name = "replay"

    def __init__(self, path: str, loop: bool, rate_hz: float):
        if not path or not Path(path).is_file():
            raise ConfigError(f"[camera_kinect] replay_file {path!r} does not exist (record one with "
                              "`hairbot record run.mcap --keys camera/rgbd`)")
        self.path, self.loop, self.rate_hz = path, loop, rate_hz
        self._frames = self._iter()

    def _iter(self):
        while True:
            found = False
            for item in read_recording(self.path, {"camera/rgbd"}):
                try:
                    frame = RgbdFrame.decode(item.data)
                except MessageError:
                    continue
                found = True
                yield Capture(frame.rgb, frame.depth, frame.K, frame.T_base_cam)
            if not found:
                raise ConfigError(f"[camera_kinect] {self.path} holds no valid camera/rgbd frames")
            if not self.loop:
                return

    def read(self, t: float) -> Capture | None:
        return next(self._frames, None)

    def close(self) -> None:
        self._frames.close()
