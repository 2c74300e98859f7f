"""[safety]: where the person's head is and how far the arm may go; read by the trajectory service
(to plan only what the driver will accept) and by the arm driver (which checks again).

The torso keep-out (`limits.BodyKeepOut.below_head`) and the keep-out for the comb's teeth
(`limits.SkullKeepOut.of_head`: skull and neck) are placed by the head centre, so moving the head
moves the person's shoulders, chest, skull and neck with it; they are on unless
`body_keep_out = false` or `skull_keep_out = false`.

The default head position is where the JACO reaches the most clicked strokes
(services/trajectory/KINEMATICS.md); the simulated person sits there. On a real robot measure the
head's position in the base frame and set these; the driver refuses anything outside them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.jaco.limits import BodyKeepOut, HeadKeepOut, SafetyLimits, SkullKeepOut, workspace_around
from common.jaco.speed_zone import SpeedZone
from common.wire import spec

DEFAULT_HEAD_CENTRE_M = (0.40, 0.05, 0.55)  # base frame, metres


@dataclass(kw_only=True)
class SafetySettings:
    """[safety]: keep-outs for the head (sphere), torso and skull, and the workspace box around the head (base frame)."""

    head_x_m: float = spec(DEFAULT_HEAD_CENTRE_M[0], lo=-1.5, hi=1.5, doc="head centre, robot base frame")
    head_y_m: float = spec(DEFAULT_HEAD_CENTRE_M[1], lo=-1.5, hi=1.5)
    head_z_m: float = spec(DEFAULT_HEAD_CENTRE_M[2], lo=-1.0, hi=2.0)
    head_radius_m: float = spec(0.09, lo=0.03, hi=0.2, doc="the arm's links stay outside this sphere")
    workspace_half_extent_m: float = spec(0.4, lo=0.1, hi=1.0, doc="the comb stays in a box this far around the head")
    max_duration_s: float = spec(60.0, lo=1, hi=600, doc="longest trajectory accepted")
    body_keep_out: bool = spec(True, doc="keep the arm's links out of the shoulders and chest below the head")
    skull_keep_out: bool = spec(True, doc="keep the comb's teeth out of the skull and neck (an adult's, around the head centre)")
    comb_depth_m: float = spec(0.01, lo=0.0, hi=0.03, doc="how deep the teeth go below the hair surface")
    transit_speed_m_s: float = spec(0.12, lo=0.01, hi=0.15, doc="the comb's speed limit away from the head (transits); "
                                    "the comb speed applies within slow_within_m of the head sphere")
    slow_within_m: float = spec(0.06, lo=0.0, hi=0.5, doc="how far from the head sphere the comb speed applies "
                                "(then the limit rises over 0.1 m to transit_speed_m_s)")

    @property
    def head_centre(self) -> np.ndarray:
        return np.array([self.head_x_m, self.head_y_m, self.head_z_m])

    def limits(self, comb_speed_m_s: float) -> SafetyLimits:
        low, high = workspace_around(self.head_centre, self.workspace_half_extent_m)
        # The comb may enter the sphere by its depth plus 5 mm: a single hair plane puts the teeth
        # up to ~0.3 mm deeper than planned on a curved head (KINEMATICS.md).
        keep_out = HeadKeepOut(self.head_centre, self.head_radius_m, min(self.comb_depth_m + 0.005, self.head_radius_m / 2))
        body = BodyKeepOut.below_head(self.head_centre) if self.body_keep_out else None
        skull = SkullKeepOut.of_head(self.head_centre) if self.skull_keep_out else None
        zone = SpeedZone(self.head_centre, self.head_radius_m, self.transit_speed_m_s, self.slow_within_m)
        return SafetyLimits(workspace_min=low, workspace_max=high, comb_speed_m_s=comb_speed_m_s,
                            max_duration_s=self.max_duration_s, head=keep_out, body=body, skull=skull, speed_zone=zone)
