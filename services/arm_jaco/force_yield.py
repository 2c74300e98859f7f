"""Force yield: the comb gives way, out of the hair, when it presses harder than it should.

The camera sees the top of the hair, never the scalp, and the person moves: where hair is thin
(the hairline, short hair) or the head sways towards the comb, a trajectory planned at a fixed
depth below the measured surface presses on skin. Rather than let the force climb to the stop
limit and abort the stroke, the driver moves the comb back along its teeth (tool -z, out of the
hair) while the force is above a share of the limit, and lets it return to the planned depth once
the force has dropped well below that. Only while the stroke runs: once a stop begins, the stop
ramp or giving way runs as planned (yield on top of a stop ramp, tried near a singular pose in
the swaying-head study, made the force worse: sway_study.py). This is the hybrid position/force
idea the paper leaves to future work, in its simplest form. Off by default: the study found it
cuts the typical force but worsens the worst force stop (the arm_jaco README has the figures).

    rate = min(gain * (F - start), max_speed)     when F > start = start_fraction * limit
    rate = -return_speed                          when F < release_fraction * limit
    offset = clip(offset + rate * dt, 0, max_offset)

The driver turns each cycle's change of the offset into a small move of the comb along its teeth
(damped least squares on the Jacobian at the commanded pose, within the joints' speeds), on top
of the planned step (`ArmDriver._yielded`). The force stop at the limit stays either way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, kw_only=True)
class YieldSettings:
    """Fractions of the run's force limit; metres, seconds. enabled False (the default, see the
    arm_jaco README's measurements): plain position control and the force stop."""

    enabled: bool = False
    start_fraction: float = 0.5
    release_fraction: float = 0.3
    gain_m_per_n_s: float = 0.05
    max_speed_m_s: float = 0.1
    return_speed_m_s: float = 0.005
    max_offset_m: float = 0.02

    def __post_init__(self) -> None:
        if not 0.0 < self.release_fraction < self.start_fraction < 1.0:
            raise ValueError("force yield: need 0 < release_fraction < start_fraction < 1")
        if min(self.gain_m_per_n_s, self.max_speed_m_s, self.return_speed_m_s, self.max_offset_m) <= 0.0:
            raise ValueError("force yield: gain, speeds and max_offset_m must be positive")


class ForceYield:
    """The comb's yield offset over one run (m, >= 0), updated once per control cycle."""

    def __init__(self, settings: YieldSettings, limit_n: float, dt: float) -> None:
        self.settings, self.limit_n, self.dt = settings, limit_n, dt
        self.offset_m = 0.0

    def update(self, force_n: float) -> float:
        """Feed this cycle's force (N); returns the new offset (m)."""
        s = self.settings
        if not s.enabled:
            return 0.0
        start = s.start_fraction * self.limit_n
        if force_n > start:
            rate = min(s.gain_m_per_n_s * (force_n - start), s.max_speed_m_s)
        elif force_n < s.release_fraction * self.limit_n:
            rate = -s.return_speed_m_s
        else:
            rate = 0.0
        self.offset_m = float(np.clip(self.offset_m + rate * self.dt, 0.0, s.max_offset_m))
        return self.offset_m
