"""The simulated Kinect: renders the simulated world, which the simulated arm's strokes change."""

from __future__ import annotations

import numpy as np

from services.camera_kinect.sources import Capture
from services.sim_world.settings import SimSettings, build_world


class SimSource:
    name = "sim"

    def __init__(self, sim: SimSettings, rate_hz: float):
        self.world = build_world(sim)
        self.view, self.rate_hz = sim.view, rate_hz
        self.world.layers(self.view)  # the slow part (rasterising strands), once, before the stream starts

    def read(self, t: float) -> Capture:
        f = self.world.render(self.view, t)
        return Capture(f.rgb, f.depth_mm, f.K, f.T_base_cam)

    def apply_stroke(self, poses: np.ndarray, times_s: np.ndarray, width_m: float, depth_m: float) -> None:
        self.world.apply_stroke(poses, times_s, width_m, depth_m)
        self.world.layers(self.view)

    def close(self) -> None:
        pass
