"""The heartbeat watchdog: is whoever accepted the running stroke still there?

Whoever accepts a stroke (the web page through ui_bridge, or `hairbot stroke`) sends `ui/heartbeat`
naming that trajectory while it runs. Times are the driver's monotonic clock at receipt (s), not the
heartbeat's stamp, so clocks on other machines do not matter. The accept itself counts as the first
beat: the accepter has `timeout_s` to send the next one.
"""

from __future__ import annotations

from common.messages import Heartbeat


class HeartbeatWatchdog:
    def __init__(self, timeout_s: float) -> None:
        if timeout_s <= 0:
            raise ValueError("the heartbeat timeout must be positive")
        self.timeout_s = timeout_s
        self.trajectory_id: str | None = None
        self._last_s = 0.0

    def arm(self, trajectory_id: str, now_s: float) -> None:
        """Start watching the heartbeat of `trajectory_id` (it has just been accepted)."""
        self.trajectory_id, self._last_s = trajectory_id, now_s

    def disarm(self) -> None:
        self.trajectory_id = None

    def beat(self, heartbeat: Heartbeat, now_s: float) -> None:
        """A heartbeat arrived; only one naming the watched trajectory counts."""
        if self.trajectory_id is not None and heartbeat.trajectory_id == self.trajectory_id:
            self._last_s = now_s

    def silence_s(self, now_s: float) -> float:
        """Seconds since the last beat of the watched trajectory."""
        return now_s - self._last_s

    def expired(self, now_s: float) -> bool:
        return self.trajectory_id is not None and self.silence_s(now_s) > self.timeout_s
