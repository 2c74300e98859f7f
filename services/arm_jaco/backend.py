"""The arm behind a small interface: a simulated default (`sim_arm.py`) and the JACO 2 (`jaco_arm.py`).

The driver (`arm_driver.py`) talks only to `ArmBackend`: once per control cycle it reads the arm
and commands the next joint target. `main.open_backend` imports a backend's module only when it
is chosen, so the hardware SDK is never loaded for the simulator.

Conventions: joint angles in radians in the Kinova SDK's convention
(common/jaco/model.py), velocities in rad/s, forces in newtons, poses 4x4 in the robot base frame.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar, Self

import numpy as np


@dataclass(frozen=True)
class JointReading:
    """One reading of the arm: joint angles q (6,) rad, velocities dq (6,) rad/s, and the estimated
    magnitude of the force on the comb, N."""

    q: np.ndarray
    dq: np.ndarray
    force_n: float


@dataclass(frozen=True)
class ExecutedStroke:
    """What the comb did during one run (simulated arms only): its poses (N, 4, 4) in the base frame
    at times_s (N,) on the simulated world's clock, with the comb's width and tooth length, m."""

    poses: np.ndarray
    times_s: np.ndarray
    width_m: float
    depth_m: float


class ArmBackend(ABC):
    """A six-joint arm commanded once per control cycle."""

    name: ClassVar[str]

    @abstractmethod
    def read(self) -> JointReading:
        """The arm now. Raises `common.errors.HardwareUnavailable` when the arm stops answering."""

    @abstractmethod
    def command(self, q: np.ndarray, dq: np.ndarray) -> None:
        """Be at joint angles q (6,) rad at the end of this control cycle, moving at dq (6,) rad/s.

        The driver sends only what it has validated; a backend still clamps to the arm's limits.
        """

    def start_stroke(self) -> None:
        """A run begins (the arm is at rest): re-zero force estimates, start recording."""

    def end_stroke(self) -> ExecutedStroke | None:
        """A run has ended (done or stopped): what the comb did, if this backend records it."""
        return None

    def close(self) -> None:
        """Leave the arm at rest and release it."""

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
