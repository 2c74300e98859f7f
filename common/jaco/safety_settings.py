"""[safety]: where the person's head is and how far the arm may go; read by the trajectory service
(to plan only what the driver will accept) and by the arm driver (which checks again).

The torso keep-out (`limits.BodyKeepOut.below_head`), the keep-out for the comb's teeth
(`limits.SkullKeepOut.of_head`: skull and neck) and the one for the whole comb
(`limits.FaceKeepOut.of_head`: the face) are placed by the head centre, so moving the head moves the
person's shoulders, chest, skull, neck and face with it; they are on unless `body_keep_out = false`,
`skull_keep_out = false` or `face_keep_out = false`.

The default head position is where the JACO reaches the most clicked strokes
(services/trajectory/KINEMATICS.md); the simulated person sits there. On a real robot measure the
head's position in the base frame and set these; the driver refuses anything outside them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.jaco.limits import BodyKeepOut, FaceKeepOut, HeadKeepOut, SafetyLimits, SkullKeepOut, workspace_around
from common.jaco.speed_zone import SpeedZone
from common.messages import HeadEstimate
from common.wire import spec

DEFAULT_HEAD_CENTRE_M = (0.40, 0.05, 0.55)  # base frame, metres


@dataclass(kw_only=True)
class SafetySettings:
    """[safety]: keep-outs for the head (sphere), torso, skull and face, and the workspace box around the head (base frame)."""

    head_x_m: float = spec(DEFAULT_HEAD_CENTRE_M[0], lo=-1.5, hi=1.5, doc="head centre, robot base frame")
    head_y_m: float = spec(DEFAULT_HEAD_CENTRE_M[1], lo=-1.5, hi=1.5)
    head_z_m: float = spec(DEFAULT_HEAD_CENTRE_M[2], lo=-1.0, hi=2.0)
    head_radius_m: float = spec(0.09, lo=0.03, hi=0.2, doc="the arm's links stay outside this sphere")
    workspace_half_extent_m: float = spec(0.4, lo=0.1, hi=1.0, doc="the comb stays in a box this far around head_x/y/z_m")
    max_duration_s: float = spec(60.0, lo=1, hi=600, doc="longest trajectory accepted")
    body_keep_out: bool = spec(True, doc="keep the arm's links out of the shoulders and chest below the head")
    skull_keep_out: bool = spec(True, doc="keep the comb's teeth out of the skull and neck (an adult's, around the head centre)")
    face_keep_out: bool = spec(True, doc="keep the whole comb off the face (an adult's: brow, cheeks, nose, chin), "
                               "whatever the hair mask says; off only for tests that press elsewhere on purpose")
    comb_depth_m: float = spec(0.01, lo=0.0, hi=0.03, doc="how deep the teeth go below the hair surface")
    transit_speed_m_s: float = spec(0.12, lo=0.01, hi=0.15, doc="the comb's speed limit away from the head (transits); "
                                    "the comb speed applies within slow_within_m of the head sphere")
    slow_within_m: float = spec(0.06, lo=0.0, hi=0.5, doc="how far from the head sphere the comb speed applies "
                                "(then the limit rises over 0.1 m to transit_speed_m_s)")
    follow_head: bool = spec(False, doc="plan and check against the head the camera sees (head/estimate: needs "
                             "[segmenter] head_reference); head_x/y/z_m then bound it")
    head_bounds_m: float = spec(0.10, lo=0.0, hi=0.3, doc="follow_head: the estimate must be this near head_x/y/z_m")
    head_moved_m: float = spec(0.02, lo=0.005, hi=0.1, doc="follow_head: a head this far from where a stroke was "
                               "planned stops it (the comb gives way)")
    shift_stroke_from_m: float = spec(0.005, lo=0.0, hi=0.1, doc="follow_head: a head that moved more than this since a "
                                      "stroke was planned (and at most head_moved_m) shifts the rest of the stroke "
                                      "with it; head_moved_m or more: no shifting")
    head_estimate_max_age_s: float = spec(0.5, lo=0.05, hi=5.0, doc="follow_head: an older estimate is none")
    head_lead_s: float = spec(0.04, lo=0.0, hi=0.2, doc="follow_head: how long after its frame an estimate reaches the "
                              "arm; the stroke follows, and the driver checks, the head this far ahead at its "
                              "latest speed (services/arm_jaco/head_motion.py); 0: where the estimate saw it")

    @property
    def head_centre(self) -> np.ndarray:
        return np.array([self.head_x_m, self.head_y_m, self.head_z_m])

    def limits(self, comb_speed_m_s: float, head_centre: np.ndarray | None = None) -> SafetyLimits:
        """The limits with the head (and the person's keep-outs under it) at `head_centre`, base
        frame (default: the configured head_x/y/z_m); the workspace box stays at the configured head."""
        centre = self.head_centre if head_centre is None else np.asarray(head_centre, dtype=np.float64).reshape(3)
        # The box is where the arm may go in the room, set up with it: around the configured head,
        # not the estimate. Moved with a head 6 cm over, it left the arm's rest pose outside and
        # refused every stroke (studies/moved_person_study.py).
        low, high = workspace_around(self.head_centre, self.workspace_half_extent_m)
        # The comb may enter the sphere by its depth plus 5 mm: a single hair plane puts the teeth
        # up to ~0.3 mm deeper than planned on a curved head (KINEMATICS.md).
        keep_out = HeadKeepOut(centre, self.head_radius_m, min(self.comb_depth_m + 0.005, self.head_radius_m / 2))
        body = BodyKeepOut.below_head(centre) if self.body_keep_out else None
        skull = SkullKeepOut.of_head(centre) if self.skull_keep_out else None
        face = FaceKeepOut.of_head(centre) if self.face_keep_out else None
        zone = SpeedZone(centre, self.head_radius_m, self.transit_speed_m_s, self.slow_within_m)
        return SafetyLimits(workspace_min=low, workspace_max=high, comb_speed_m_s=comb_speed_m_s,
                            max_duration_s=self.max_duration_s, head=keep_out, body=body, skull=skull, face=face,
                            speed_zone=zone)

    def head_to_plan(self, estimate: HeadEstimate | None, age_s: float) -> tuple[np.ndarray | None, str]:
        """Where to place the head for planning and checking: the configured centre, or with
        follow_head the latest estimate (`age_s` since it arrived), if it is ok, fresh and within
        head_bounds_m of the configured centre; otherwise (None, why)."""
        if not self.follow_head:
            return self.head_centre, ""
        if estimate is None or age_s > self.head_estimate_max_age_s:
            return None, ("no recent head estimate (head/estimate): is the segmenter running with "
                          "[segmenter] head_reference set?")
        if not estimate.ok:
            return None, f"the head is not seen well enough: {estimate.reason}"
        off = float(np.linalg.norm(estimate.centre_m - self.head_centre))
        if off > self.head_bounds_m:
            return None, (f"the person is not where the arm was set up for: the head is {off * 100:.0f} cm from "
                          f"there (at most {self.head_bounds_m * 100:.0f} cm)")
        return np.asarray(estimate.centre_m, dtype=np.float64), ""

