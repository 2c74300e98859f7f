"""Where the head is now, not where its latest estimate saw it: a constant-velocity look ahead.

A head estimate reaches the driver some 0.07-0.1 s after its frame was taken (camera, tracking,
bus), so a head moving at 4.5 cm/s (a person shifting 3 cm in the seat over a second) is ~4 mm
further on than its estimate says; the comb's teeth pass a few millimetres above the skull, and
a stroke that followed the estimate pressed 8.7 mm into a head moving into it (the head-shift
study, 1 s shifts). So the stroke follows, and the driver checks, the head at

    centre + v * min(lead_s + time since that estimate arrived, max_ahead_s)

with v the least-squares slope of the centres of the ok estimates from the last `window_s` of
frame time (their frames' own stamps, one clock: the camera's), and `lead_s` ([safety]
head_lead_s) up to the latency from a frame to its estimate at the driver. Looking ahead by the
whole latency (0.08 s in the head-shift study) served a person shifting 3 cm over a second best
(4.9 mm into the skull, 2.6 N) but a person only swaying worst (7.8 mm, 5.0 N: a force stop),
the sway's turns being what a constant velocity gets wrong; 0.04 s: 6.4 mm, 3.8 N and 2.6 mm,
1.9 N; none: 8.0 mm, 5.1 N and 1.3 mm, 1.5 N (the same six plans, 25 Dec). Fitting over a window rather than
differencing two estimates keeps the estimate's millimetre of noise from turning into centimetres
per second; fewer than `min_estimates` in the window, or a gap, look ahead nothing.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class HeadMotionSettings:
    lead_s: float  # [safety] head_lead_s: its one home
    window_s: float = 0.12
    min_estimates: int = 3
    max_speed_m_s: float = 0.2  # a faster fit is noise or a lost track: no look ahead
    max_ahead_s: float = 0.2  # never further ahead than this (estimates come every 33 ms)

    def __post_init__(self) -> None:
        if self.lead_s < 0 or self.window_s <= 0 or self.min_estimates < 2 or self.max_speed_m_s <= 0 or self.max_ahead_s < 0:
            raise ValueError("head motion: lead_s, max_ahead_s >= 0, window_s, max_speed_m_s > 0, min_estimates >= 2")


class HeadMotion:
    """The ok head estimates of the last `window_s`: their velocity, and where the head is now."""

    def __init__(self, settings: HeadMotionSettings) -> None:
        self.settings = settings
        self._seen: deque[tuple[float, np.ndarray]] = deque()  # (frame time s, centre)

    def add(self, frame_time_s: float, centre: np.ndarray | None) -> None:
        """An estimate from the frame taken at `frame_time_s` (the camera's clock); None: not ok."""
        if centre is None:
            self._seen.clear()
            return
        if self._seen and frame_time_s <= self._seen[-1][0]:  # a repeat or a stamp gone back: start again
            self._seen.clear()
        self._seen.append((float(frame_time_s), np.asarray(centre, dtype=np.float64).copy()))
        while self._seen[0][0] < frame_time_s - self.settings.window_s:
            self._seen.popleft()

    def velocity(self) -> np.ndarray:
        """(3,) m/s, base frame: zero with too few estimates in the window or an implausible speed."""
        if len(self._seen) < self.settings.min_estimates:
            return np.zeros(3)
        t = np.array([s[0] for s in self._seen])
        c = np.array([s[1] for s in self._seen])
        dt = t - t.mean()
        v = (dt @ (c - c.mean(axis=0))) / float(dt @ dt)
        return v if float(np.linalg.norm(v)) <= self.settings.max_speed_m_s else np.zeros(3)

    def ahead(self, centre: np.ndarray, since_arrival_s: float) -> np.ndarray:
        """Where the head seen at `centre` by the latest estimate is now, `since_arrival_s` after it came."""
        s = self.settings
        return np.asarray(centre, dtype=np.float64) + self.velocity() * min(s.lead_s + max(since_arrival_s, 0.0), s.max_ahead_s)
