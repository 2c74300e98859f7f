"""Reference comb strokes on the simulated head: along the groomed flow (a good stroke) or across it.

Used by tests, the docs' before/after picture and anyone who needs a known-good stroke; a planner
would produce its own from images. Poses follow combing.py's tool frame convention.
"""

from __future__ import annotations

import numpy as np

from .flow_field import groomed_flow
from .head import Head
from .style import HairStyle


def surface_stroke(
    head: Head,
    style: HairStyle,
    start_head: np.ndarray,
    length_m: float,
    tip_height_m: float,
    across: bool = False,
    step_m: float = 0.005,
) -> np.ndarray:
    """Comb poses (N, 4, 4) in the head frame, tips `tip_height_m` above the scalp, starting over
    the scalp point nearest `start_head`, for `length_m`.

    Along the flow the comb goes where groomed hair goes: over the head while the hair lies on
    it, then down with the hair where it leaves the head (not in along the neck). Across, it
    keeps to the head at right angles to the flow."""
    p = head.project_to_surface(np.asarray(start_head, float)[None])
    p = p + tip_height_m * head.normal(p)
    poses = []
    for _ in range(int(np.ceil(length_m / step_m)) + 1):
        d = head.sdf(p)[0]
        n = head.normal(p)
        flow = groomed_flow(head, style, p, n)[0]
        n = n[0]
        y = np.cross(n, flow) if across else flow - min(flow @ n, 0.0) * n
        y /= np.linalg.norm(y)
        T = np.eye(4)
        T[:3, 0], T[:3, 1], T[:3, 2] = np.cross(y, -n), y, -n
        T[:3, 3] = p[0]
        poses.append(T)
        p = p + step_m * y[None]
        d_next = head.sdf(p)[0]
        if across or d_next < tip_height_m or d_next <= d:  # stay on the hair over the head
            p = p + (tip_height_m - d_next) * head.normal(p)
    return np.array(poses)


def to_base(poses_head: np.ndarray, T_base_head: np.ndarray, speed_m_s: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Head-frame poses into the base frame, with times (s) for a constant comb speed."""
    poses = T_base_head @ poses_head
    gaps = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1)
    return poses, np.concatenate([[0.0], np.cumsum(gaps) / speed_m_s])
