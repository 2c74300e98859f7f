"""The can-start region: the planner's probes (path/probes: start points over the hair, each with
the path a click there gets) planned one by one in the trajectory service's idle time, exactly as
a click's path is planned for its preview, from the arm's joints at the time; what each gave goes
out as path/region while the sweep goes on.

A probe is one full plan (40-330 ms on the default scene, most under 100 ms), so a sweep of a
head's ~60 cells takes seconds: the region is the answer for the sweep's frame, and the planner
sends a new sweep soon after one is complete. Until a new sweep has tried a cell, its region says
what the sweep before found there (`tried` tells them apart), so the region never blinks empty
between sweeps. Nothing here plans; the service's desk does.
"""

from __future__ import annotations

import numpy as np

from common.messages import REGION_OK, REGION_REFUSED, REGION_UNKNOWN, HairMask, PathProbes, PathRegion, RgbdFrame


class RegionSweep:
    """One sweep's probes with the frame and mask they were traced on, and what each gave so far."""

    def __init__(self, probes: PathProbes, frame: RgbdFrame, mask: HairMask, before: RegionSweep | None = None) -> None:
        self.probes, self.frame, self.mask = probes, frame, mask
        self.paths = probes.paths()
        self.state = np.full(len(self.paths), REGION_UNKNOWN, np.uint8)
        self.why = np.full(len(self.paths), -1, np.int16)
        self.tried = np.zeros(len(self.paths), bool)
        self.reasons: list[str] = []
        self.plan_ms = 0.0
        if before is not None and before.probes.cell_px == probes.cell_px:
            known = {cell: k for k, cell in enumerate(before.cells()) if before.state[k] != REGION_UNKNOWN}
            for k, cell in enumerate(self.cells()):
                if (j := known.get(cell)) is not None:
                    self._set(k, before.reasons[before.why[j]] if before.state[j] == REGION_REFUSED else "")

    def cells(self) -> list[tuple[int, int]]:
        """Each start's cell (row, column)."""
        c = self.probes.cell_px
        return [(int(y) // c, int(x) // c) for x, y in np.asarray(self.probes.starts)]

    def next(self) -> int | None:
        """The first probe not tried yet, or None when the sweep is complete."""
        left = np.flatnonzero(~self.tried)
        return int(left[0]) if len(left) else None

    def record(self, index: int, reason: str, plan_ms: float) -> None:
        """What probe `index` gave: empty `reason` when the arm can comb it, else why not."""
        self._set(index, reason)
        self.tried[index] = True
        self.plan_ms += plan_ms

    def _set(self, index: int, reason: str) -> None:
        if reason:
            if reason not in self.reasons:
                self.reasons.append(reason)
            self.state[index], self.why[index] = REGION_REFUSED, self.reasons.index(reason)
        else:
            self.state[index], self.why[index] = REGION_OK, -1

    def region(self) -> PathRegion:
        p = self.probes
        return PathRegion(frame_stamp_ns=p.frame_stamp_ns, frame_seq=p.frame_seq, probe_id=p.probe_id, cell_px=p.cell_px,
                          starts=np.asarray(p.starts, np.float32), state=self.state.copy(), why=self.why.copy(),
                          tried=self.tried.astype(np.uint8),
                          reasons=list(self.reasons), complete=self.next() is None, plan_ms=self.plan_ms)
