"""Where a path of pixels meets a region of the image: the planner ends strokes before the face,
and the trajectory service refuses a path that crosses it, by the same rule."""

from __future__ import annotations

import numpy as np


def points_before(region: np.ndarray, points: np.ndarray) -> int:
    """How many leading points of a path (N, 2) (x, y) px come before it first enters `region`
    (H, W bool): neither a kept point nor the way between two kept ones touches it (the steps are
    sampled every pixel: a step can be longer than a sliver of the region is wide). N when the
    path never enters it; outside the image is outside the region."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(p) == 0:
        return 0
    steps = np.diff(p, axis=0)
    n = max(int(np.ceil(np.max(np.abs(steps)))) if len(steps) else 1, 1)  # samples per step
    t = np.arange(n) / n  # from a point up to (not including) the next
    samples = np.concatenate([(p[:-1, None, :] + t[None, :, None] * steps[:, None, :]).reshape(-1, 2), p[-1:]])
    cols, rows = np.round(samples).astype(int).T
    h, w = region.shape
    inside = (cols >= 0) & (cols < w) & (rows >= 0) & (rows < h)
    hit = np.zeros(len(samples), dtype=bool)
    hit[inside] = region[rows[inside], cols[inside]]
    if not hit.any():
        return len(p)
    first = int(np.argmax(hit))
    step, offset = divmod(first, n)
    return step if offset == 0 else step + 1  # the point itself, or on the way from it to the next
