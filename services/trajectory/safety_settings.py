"""[safety]: where the person's head is and how far the arm may go; read by the trajectory service
(to plan only what the driver will accept) and by the arm driver (which checks again).

Defaults describe the simulated person (services/sim_world/head.py). On a real robot measure the
head's position in the base frame and set these; the driver refuses anything outside them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.wire import spec
from services.sim_world.head import DEFAULT_CENTRE_M
from services.trajectory.limits import HeadKeepOut, SafetyLimits, workspace_around


@dataclass(kw_only=True)
class SafetySettings:
    """[safety]: the head's keep-out sphere and the workspace box around it (base frame)."""

    head_x_m: float = spec(DEFAULT_CENTRE_M[0], lo=-1.5, hi=1.5, doc="head centre, robot base frame")
    head_y_m: float = spec(DEFAULT_CENTRE_M[1], lo=-1.5, hi=1.5)
    head_z_m: float = spec(DEFAULT_CENTRE_M[2], lo=-1.0, hi=2.0)
    head_radius_m: float = spec(0.09, lo=0.03, hi=0.2, doc="the arm's links stay outside this sphere")
    workspace_half_extent_m: float = spec(0.4, lo=0.1, hi=1.0, doc="the comb stays in a box this far around the head")
    max_duration_s: float = spec(60.0, lo=1, hi=600, doc="longest trajectory accepted")
    comb_depth_m: float = spec(0.01, lo=0.0, hi=0.03, doc="how deep the teeth go below the hair surface")

    @property
    def head_centre(self) -> np.ndarray:
        return np.array([self.head_x_m, self.head_y_m, self.head_z_m])

    def limits(self, comb_speed_m_s: float) -> SafetyLimits:
        low, high = workspace_around(self.head_centre, self.workspace_half_extent_m)
        # The comb may enter the sphere by its depth plus 5 mm: a single hair plane puts the teeth
        # up to ~0.3 mm deeper than planned on a curved head (KINEMATICS.md).
        keep_out = HeadKeepOut(self.head_centre, self.head_radius_m, min(self.comb_depth_m + 0.005, self.head_radius_m / 2))
        return SafetyLimits(workspace_min=low, workspace_max=high, comb_speed_m_s=comb_speed_m_s,
                            max_duration_s=self.max_duration_s, head=keep_out)
