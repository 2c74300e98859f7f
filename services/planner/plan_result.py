"""What a planner returns: one stroke in pixels, or a reason why there is none."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

ParamValue = float | int | str | bool


@dataclass(frozen=True)
class PlanResult:
    """One planned stroke.

    points: (N, 2) float64 pixel coordinates (x right, y down), the start first.
    method: "image", "straight" or "mesh".
    params: the parameters the path was planned with (JSON-ready scalars).
    stop_reason: why the path ends (path_integrator.StopReason values, "face" before the face, "max_length_m" where
        the stroke was cut at its length on the head, or "reached_bottom").
    elapsed_s: wall time of the planning call (s), not counting per-frame preparation.
    points_3d: (N, 3) float64 metres, base frame (camera frame if no T_base_cam was given), for
        the mesh baseline; None for the image-based methods (the trajectory module maps pixels).
    """

    points: np.ndarray
    method: str
    params: dict[str, ParamValue]
    stop_reason: str
    elapsed_s: float
    points_3d: np.ndarray | None = field(default=None)

    @property
    def length_px(self) -> float:
        """Polyline length in pixels."""
        return float(np.sum(np.linalg.norm(np.diff(self.points, axis=0), axis=1)))


class PlanError(Exception):
    """No path can be planned. `reason` is a short machine-readable code; str() explains it."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason
