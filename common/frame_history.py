"""Recent camera frames and hair masks, paired by frame seq: for services that act on the frame a
user clicked on (the planner, the trajectory service), not merely the latest one.

The segmenter may skip frames, so a frame is paired with the newest mask computed from it or from
an earlier frame no more than `max_mask_lag_s` before it, or else with the first mask of a later
frame within that time.
"""

from __future__ import annotations

import collections
from typing import Callable

from common.messages import HairMask, RgbdFrame


class FrameUnavailable(Exception):
    """No frame or mask for a request; `reason` is a short code, str() says it in plain words."""

    def __init__(self, reason: str, message: str):
        super().__init__(message)
        self.reason = reason


class FrameHistory:
    def __init__(self, history_s: float = 2.0, max_mask_lag_s: float = 0.5):
        self.history_s, self.max_mask_lag_s = history_s, max_mask_lag_s
        self._frames: collections.OrderedDict[int, RgbdFrame] = collections.OrderedDict()
        self._masks: collections.OrderedDict[int, HairMask] = collections.OrderedDict()

    def add_frame(self, frame: RgbdFrame) -> None:
        self._frames[frame.seq] = frame
        self._trim(self._frames, frame.stamp_ns, lambda f: f.stamp_ns)

    def add_mask(self, mask: HairMask) -> None:
        self._masks[mask.frame_seq] = mask
        self._trim(self._masks, mask.frame_stamp_ns, lambda m: m.frame_stamp_ns)

    def _trim(self, store: collections.OrderedDict, newest_ns: int, stamp: Callable) -> None:
        while store and newest_ns - stamp(next(iter(store.values()))) > self.history_s * 1e9:
            store.popitem(last=False)

    def frame(self, frame_seq: int = -1) -> RgbdFrame:
        """Frame `frame_seq` (or the nearest earlier one held, if it was skipped); for -1 the latest
        frame with a mask (a busy segmenter runs behind the camera), else the latest."""
        if not self._frames:
            raise FrameUnavailable("no_frame", "no camera frame has arrived yet: is camera_kinect running?")
        if frame_seq < 0:
            masked = [seq for seq in reversed(self._masks) if seq in self._frames]
            frame_seq = masked[0] if masked else next(reversed(self._frames))
        if frame_seq in self._frames:
            return self._frames[frame_seq]
        # Latest-only delivery may have skipped the very frame the user clicked on: the nearest
        # earlier one held shows the same scene a few ms before.
        earlier = [seq for seq in self._frames if seq < frame_seq]
        if earlier and next(iter(self._frames)) < frame_seq:
            return self._frames[earlier[-1]]
        raise FrameUnavailable("stale_frame", f"frame {frame_seq} is no longer held (only the last "
                                              f"{self.history_s:g} s are): pick the point again")

    def newest(self) -> RgbdFrame:
        """The newest frame held, masked or not: what a page showing the live view shows."""
        if not self._frames:
            raise FrameUnavailable("no_frame", "no camera frame has arrived yet: is camera_kinect running?")
        return next(reversed(self._frames.values()))

    def mask_for(self, frame: RgbdFrame) -> HairMask:
        """The newest mask of this frame or an earlier one within the lag; failing that, the first
        of a later frame within the lag (latest-only delivery may have skipped the frame's own)."""
        near = [m for m in self._masks.values() if abs(frame.stamp_ns - m.frame_stamp_ns) <= self.max_mask_lag_s * 1e9]
        before = [m for m in near if m.frame_seq <= frame.seq]
        after = [m for m in near if m.frame_seq > frame.seq]
        if before or after:
            return before[-1] if before else after[0]
        raise FrameUnavailable("no_mask", f"no hair mask for frame {frame.seq} yet: is the segmenter running?")
