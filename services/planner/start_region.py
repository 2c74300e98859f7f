"""The planner's side of the can-start region: when to send a sweep of probes (path/probes), the
newest region the trajectory service sent back (path/region), and what it says of a start.

A sweep is one start per `cell_px` cell of the hair with the path a click there gets
(start_grid.py). A new one goes `every_s` after the last one's region is complete, or `timeout_s`
after the last one went if no complete region came; each puts its starts at another quarter of
their cells. The paths of the last PROBES_KEPT sweeps are kept: a session picks among the yes
starts by the hair their paths would comb.
"""

from __future__ import annotations

import time
import uuid
from dataclasses import dataclass

import numpy as np

from common.messages import REGION_OK, REGION_REFUSED, PathProbes, PathRegion
from services.planner.frame_planner import FramePlanner
from services.planner.plan_result import PlanError
from services.planner.start_grid import probe_paths

PROBES_KEPT = 4  # sweeps whose paths are kept: a region answers the newest, or one or two before it


@dataclass(frozen=True)
class RegionSettings:
    cell_px: int = 20  # one probe per cell this wide
    every_s: float = 2.0  # a new sweep at most this often, once the last one's region is complete
    timeout_s: float = 60.0  # a sweep whose region is not complete by then is replaced
    max_age_s: float = 30.0  # a region this old no longer answers clicks


class StartRegion:
    def __init__(self, settings: RegionSettings = RegionSettings()) -> None:
        self.s = settings
        self.region: tuple[PathRegion, float] | None = None  # the newest region and when it came (monotonic s)
        self._sweep: tuple[str, float] | None = None  # (probe id, sent at); an empty id: its region is complete
        self._sweeps = 0  # sweeps sent
        self._probed: dict[str, list[np.ndarray]] = {}  # the paths of the last sweeps sent, by probe id

    def probes(self, frame_stamp_ns: int, frame_seq: int, planner: FramePlanner, now: float) -> PathProbes | None:
        """A new sweep on the frame whose field `planner` holds, when one is due."""
        if self._sweep is not None:
            out, sent = self._sweep
            if now - sent < (self.s.timeout_s if out else self.s.every_s):
                return None
        starts, paths = probe_paths(planner, self.s.cell_px, self._sweeps)
        self._sweeps += 1
        probe_id = uuid.uuid4().hex[:12]
        self._sweep = (probe_id, now)
        self._probed[probe_id] = paths
        while len(self._probed) > PROBES_KEPT:
            self._probed.pop(next(iter(self._probed)))
        points = np.concatenate(paths) if paths else np.zeros((0, 2))
        return PathProbes(frame_stamp_ns=frame_stamp_ns, frame_seq=frame_seq, probe_id=probe_id,
                          cell_px=self.s.cell_px, starts=starts.astype(np.float32),
                          lengths=np.array([len(p) for p in paths], np.int32), points=points.astype(np.float32))

    def add(self, region: PathRegion, now: float) -> None:
        """The trajectory service's region for a sweep; once complete, the next sweep may go."""
        self.region = (region, now)
        if region.complete and self._sweep is not None and self._sweep[0] == region.probe_id:
            self._sweep = ("", self._sweep[1])

    def _fresh(self, now: float | None) -> PathRegion | None:
        now = time.monotonic() if now is None else now
        if self.region is None or now - self.region[1] > self.s.max_age_s:
            return None
        return self.region[0]

    def start(self, x: float, y: float, now: float | None = None) -> tuple[float, float]:
        """Where a stroke picked at pixel (x, y) starts, by the newest region (no older than
        `max_age_s`): at the start it checked in that cell when it said yes there (a pixel beside
        it may run a path the arm cannot comb: clicks anywhere in the yes cells gave previews the
        arm accepts far less often, `hairbot bench region`); at (x, y) itself where it has not
        tried the cell, its tries disagree, or it is too old. PlanError "cannot_start_here" where
        it said no, with why."""
        region, k = self._cell(x, y, now)
        if k is None:
            return x, y
        if region.state[k] == REGION_REFUSED:
            raise PlanError("cannot_start_here", f"the arm cannot comb a stroke from here: {region.reasons[region.why[k]]}")
        return float(region.starts[k][0]), float(region.starts[k][1])

    def checked(self, x: float, y: float, now: float | None = None) -> np.ndarray | None:
        """The path (K, 2) the region's probe checked in the yes cell holding pixel (x, y), where
        its sweep's paths are still kept; None elsewhere."""
        region, k = self._cell(x, y, now)
        if k is None or region.state[k] != REGION_OK:
            return None
        paths = self._probed.get(region.probe_id)
        return None if paths is None or len(paths) != len(region.starts) else paths[k]

    def _cell(self, x: float, y: float, now: float | None) -> tuple[PathRegion | None, int | None]:
        """The newest region and the index of its start in the cell of (x, y), if it said yes or
        no there (None: no region, no start there, or not known)."""
        region = self._fresh(now)
        if region is None:
            return None, None
        cells = np.floor(np.asarray(region.starts, np.float64) / region.cell_px)
        hit = np.nonzero((cells == np.floor(np.array([x, y]) / region.cell_px)).all(axis=1))[0]
        if len(hit) == 0 or region.state[hit[0]] not in (REGION_OK, REGION_REFUSED):
            return region, None
        return region, int(hit[0])

    def yes(self, now: float | None = None) -> tuple[np.ndarray, list[np.ndarray]]:
        """The starts (K, 2) the newest region said yes to, with the paths traced from them; none
        without such a region (too old, or its sweep's paths are no longer kept)."""
        region = self._fresh(now)
        paths = None if region is None else self._probed.get(region.probe_id)
        if paths is None or len(paths) != len(region.starts):
            return np.zeros((0, 2)), []
        yes = np.flatnonzero(region.state == REGION_OK)
        return np.asarray(region.starts, np.float64)[yes], [paths[k] for k in yes]
