"""The accept gate: a preview is only remembered; it runs after a Decision that names exactly it.

A preview (`arm/trajectory`) is held with the time it arrived. A Decision opens the gate for it only
when all of these hold, checked in this order so the first failure is the reason given:

1. its trajectory_id names a held preview (never seen, already executed and forgotten ids fail);
2. the preview itself was ok (the planner did not refuse it);
3. the decision's content_hash equals the preview's;
4. the preview's content still hashes to that value (`trajectory_hash(trajectory_id, dt, q, comb_poses)`,
   recomputed here, so a preview altered after hashing cannot run);
5. the preview is at most `max_age_s` old: counted from its own stamp (when the trajectory service
   made it, by the wall clock) where that is earlier than its arrival, so a preview recorded and
   sent again an hour later is refused as an hour old; a stamp more than `max_age_s` in the
   future is refused too (the hosts' clocks must agree within that: run NTP).

An opened preview is forgotten: one accept, one run. Whether the arm is free to run it, and whether
the trajectory is within the limits, are the driver's checks (`arm_driver.py`, `trajectory_check.py`).
Times are the driver's monotonic clock in seconds.
"""

from __future__ import annotations

import time
from collections import OrderedDict

from common.messages import Decision, TrajectoryPreview, trajectory_hash


class Refused(Exception):
    """The decision does not open the gate; the message says why, in plain words."""


class PreviewGate:
    def __init__(self, max_age_s: float, capacity: int = 32) -> None:
        self.max_age_s, self.capacity = max_age_s, capacity
        self._held: OrderedDict[str, tuple[TrajectoryPreview, float]] = OrderedDict()

    def offer(self, preview: TrajectoryPreview, now_s: float, wall_ns: int | None = None) -> None:
        """Remember a preview (the oldest is dropped beyond `capacity`), as made when its stamp says
        if that is earlier than now. wall_ns: the wall clock now (default: time.time_ns())."""
        stamp_age_s = ((time.time_ns() if wall_ns is None else wall_ns) - preview.stamp_ns) / 1e9
        # from further in the future than the age allowed: its clock is wrong, so its age is unknown
        made_s = -float("inf") if stamp_age_s < -self.max_age_s else now_s - max(0.0, stamp_age_s)
        self._held.pop(preview.trajectory_id, None)
        self._held[preview.trajectory_id] = (preview, made_s)
        while len(self._held) > self.capacity:
            self._held.popitem(last=False)

    def holds(self, trajectory_id: str) -> bool:
        return trajectory_id in self._held

    def forget(self, trajectory_id: str) -> None:
        self._held.pop(trajectory_id, None)

    def open(self, decision: Decision, now_s: float) -> TrajectoryPreview:
        """The preview an accepting `decision` names exactly; raises `Refused` otherwise."""
        if not decision.accept:
            raise Refused("the decision rejects the trajectory")
        held = self._held.get(decision.trajectory_id)
        if held is None:
            raise Refused(f"no preview {decision.trajectory_id!r} is waiting (unknown, already run, or forgotten)")
        preview, received_s = held
        if not preview.ok:
            raise Refused(f"the preview was not ok: {preview.reason or 'no reason given'}")
        if decision.content_hash != preview.content_hash:
            raise Refused("the decision's content hash does not match the preview's")
        if trajectory_hash(preview.trajectory_id, preview.dt, preview.q, preview.comb_poses) != preview.content_hash:
            raise Refused("the preview's content does not match its own hash")
        if received_s == -float("inf"):
            raise Refused("the preview's stamp is in the future: the clocks of the arm's and the trajectory service's "
                          "machines disagree (run NTP on both)")
        age_s = now_s - received_s
        if age_s > self.max_age_s:
            raise Refused(f"the preview is {age_s:.0f} s old (limit {self.max_age_s:.0f} s): ask for a new one")
        self.forget(decision.trajectory_id)
        return preview
