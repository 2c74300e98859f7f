"""The can-start region: the planner's probes (path/probes: start points over the hair, each with
the path a click there gets) planned one by one in the trajectory service's idle time, exactly as
a click's path is planned for its preview, from the arm's joints at the time; what each gave goes
out as path/region while the sweep goes on.

A probe is one full plan (40-330 ms on the default scene, most under 100 ms), so a sweep of a
head's ~60 cells takes seconds: the region is the answer for the sweep's frame, and the planner
sends a new sweep soon after one is complete. Until a new sweep has tried a cell, its region says
what the sweep before showed there (`tried` tells them apart), so the region never blinks empty
between sweeps; a cell is a yes when its last try passed, a no when its last two failed, and not
known when it failed where it passed before (the class says why). Nothing here plans; the
service's desk does.
"""

from __future__ import annotations

import numpy as np

from common.messages import REGION_OK, REGION_REFUSED, REGION_UNKNOWN, HairMask, PathProbes, PathRegion, RgbdFrame


class RegionSweep:
    """One sweep's probes with the frame and mask they were traced on, and what each gave so far.

    A cell is a yes when its last try passed: a click there starts at the start that passed
    (start_region.py), planned on a newer frame. It is a no only when its last two tries failed
    (this sweep's and the one before, each from its own start in the cell and its own frame: the
    planner moves the starts between sweeps), and not known when it failed where it had passed: a
    click there is planned as any. Asking a yes to pass twice too (two starts, two frames) left the
    left view's region at 0.19 of the hair (one run) against 0.36-0.50 (five), with 82 % of the
    clicks inside ok against 68-90 % (`hairbot bench region`, 25 Dec, docs/benchmarks.md): a yes
    cell's click runs the start that passed, not the cell's other starts.
    """

    def __init__(self, probes: PathProbes, frame: RgbdFrame, mask: HairMask, before: RegionSweep | None = None) -> None:
        self.probes, self.frame, self.mask = probes, frame, mask
        self.paths = probes.paths()
        n = len(self.paths)
        self.state, self.why = np.full(n, REGION_UNKNOWN, np.uint8), np.full(n, -1, np.int16)
        self.tried = np.zeros(n, bool)
        self.found: list[str | None] = [None] * n  # this sweep's tries: "" yes, else why not
        self.reasons: list[str] = []
        self.plan_ms = 0.0
        same_grid = before is not None and before.probes.cell_px == probes.cell_px
        self._last = before.last_found() if same_grid else {}  # each cell's try before this sweep's
        shown = before.shown() if same_grid else {}
        for k, cell in enumerate(self.cells()):  # until tried, a cell shows what it showed
            if cell in shown:
                self._show(k, *shown[cell])

    def cells(self) -> list[tuple[int, int]]:
        """Each start's cell (row, column)."""
        c = self.probes.cell_px
        return [(int(y) // c, int(x) // c) for x, y in np.asarray(self.probes.starts)]

    def last_found(self) -> dict[tuple[int, int], str]:
        """Each cell's latest try: "" yes, else why not."""
        out = dict(self._last)
        out.update({cell: f for cell, f in zip(self.cells(), self.found) if f is not None})
        return out

    def shown(self) -> dict[tuple[int, int], tuple[int, str]]:
        """Each cell's state and reason as the region shows them now."""
        return {cell: (int(self.state[k]), self.reasons[self.why[k]] if self.why[k] >= 0 else "")
                for k, cell in enumerate(self.cells())}

    def next(self) -> int | None:
        """The first probe not tried yet, or None when the sweep is complete."""
        left = np.flatnonzero(~self.tried)
        return int(left[0]) if len(left) else None

    def record(self, index: int, reason: str, plan_ms: float) -> None:
        """What probe `index` gave: empty `reason` when the arm can comb it, else why not."""
        self.found[index], self.tried[index] = reason, True
        self.plan_ms += plan_ms
        last = self._last.get(self.cells()[index])
        if reason and last == "":
            self._show(index, REGION_UNKNOWN, "")  # it failed where it passed the try before
        else:
            self._show(index, REGION_REFUSED if reason else REGION_OK, reason)

    def _show(self, index: int, state: int, reason: str) -> None:
        if state == REGION_REFUSED and reason not in self.reasons:
            self.reasons.append(reason)
        self.state[index] = state
        self.why[index] = self.reasons.index(reason) if state == REGION_REFUSED else -1

    def region(self) -> PathRegion:
        p = self.probes
        return PathRegion(frame_stamp_ns=p.frame_stamp_ns, frame_seq=p.frame_seq, probe_id=p.probe_id, cell_px=p.cell_px,
                          starts=np.asarray(p.starts, np.float32), state=self.state.copy(), why=self.why.copy(),
                          tried=self.tried.astype(np.uint8),
                          reasons=list(self.reasons), complete=self.next() is None, plan_ms=self.plan_ms)
