"""The simulated Kinect: renders the simulated world, which the simulated arm's strokes change.

World time is Unix time (s), as in the simulated arm, so both see the swaying head in the same place.
"""

from __future__ import annotations

import copy
import threading

import numpy as np

from common.config import Config
from common.messages import SimTruth
from services.camera_kinect.sources import Capture
from sim_world.settings import SimSettings, build_world


def open_sim_source(config: Config, rate_hz: float) -> SimSource:
    """The simulated Kinect of the world that [sim] describes."""
    return SimSource(config.section("sim", SimSettings), rate_hz)


class SimSource:
    name = "sim"

    def __init__(self, sim: SimSettings, rate_hz: float):
        self.world = build_world(sim)
        self.view, self.rate_hz = sim.view, rate_hz
        self._lock, self._pending, self._worker = threading.Lock(), [], None
        self.world.layers(self.view)  # the slow part (rasterising strands), once, before the stream starts
        self.strokes = 0
        self._truth: list[SimTruth] = []  # measured in the background (0.5 s each), taken by the frame loop
        threading.Thread(target=self._measure, args=(self.world, 0), name="sim-truth", daemon=True).start()

    def _measure(self, world, strokes: int) -> None:
        n = world.neatness()
        truth = SimTruth(strokes=strokes, misalignment_deg=n["misalignment_deg"], aligned_fraction=n["aligned_fraction"])
        with self._lock:
            self._truth.append(truth)

    def take_truth(self) -> list[SimTruth]:
        """The ground-truth neatness measured since the last call (at the start, after strokes)."""
        with self._lock:
            out, self._truth = self._truth, []
        return out

    def read(self, t: float) -> Capture:
        rgb, depth_mm = self.world.sense(self.view, t)  # without the ground truth the camera does not send
        camera = self.world.layers(self.view).camera
        return Capture(rgb, depth_mm, camera.K.copy(), camera.T_base_cam.copy())

    def apply_stroke(self, poses: np.ndarray, times_s: np.ndarray, width_m: float, depth_m: float) -> None:
        """Comb a copy of the world in the background and swap it in: the stream never waits."""
        with self._lock:
            self._pending.append((poses, times_s, width_m, depth_m))
            if self._worker is None or not self._worker.is_alive():
                self._worker = threading.Thread(target=self._comb_pending, name="sim-combing", daemon=True)
                self._worker.start()

    def _comb_pending(self) -> None:
        while True:
            with self._lock:
                if not self._pending:
                    return
                strokes, self._pending = self._pending, []
            world = copy.deepcopy(self.world)
            for stroke in strokes:
                world.apply_stroke(*stroke)
            world.layers(self.view)  # re-rasterise the hair here, not in the frame loop
            self.world = world
            self.strokes += len(strokes)
            self._measure(world, self.strokes)

    def close(self) -> None:
        pass
