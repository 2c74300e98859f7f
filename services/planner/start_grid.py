"""Start points on a grid of cells over the hair: one per cell, at the cell's usable pixel nearest
its centre. The combing session picks its strokes among them, and the can-start region probes them
(path/probes), so that both speak of the same cells."""

from __future__ import annotations

import numpy as np

from services.planner.frame_planner import FramePlanner
from services.planner.plan_result import PlanError

PROBE_OFFSETS = ((0.0, 0.0), (-0.25, -0.25), (0.25, 0.25), (-0.25, 0.25), (0.25, -0.25))  # in cells, per sweep


def cell_starts(usable: np.ndarray, cell_px: int, offset: tuple[float, float] = (0.0, 0.0)) -> dict[tuple[int, int], tuple[float, float]]:
    """{(row, column) of a cell of `cell_px`: (x, y)} for every cell with a usable pixel ((H, W)
    bool), that pixel being the one nearest the cell's centre moved by `offset` (x, y) px (the
    first among equals)."""
    ys, xs = np.nonzero(usable)
    if len(xs) == 0:
        return {}
    columns = -(-usable.shape[1] // cell_px)
    cell = (ys // cell_px) * columns + xs // cell_px
    distance = (xs % cell_px - cell_px / 2 - offset[0]) ** 2 + (ys % cell_px - cell_px / 2 - offset[1]) ** 2
    ranked = np.lexsort((distance, cell))  # by cell, then by distance
    ids, first = np.unique(cell[ranked], return_index=True)
    return {divmod(int(k), columns): (float(xs[j]), float(ys[j])) for k, j in zip(ids, ranked[first])}


def probe_paths(planner: FramePlanner, cell_px: int, sweep: int = 0, min_share: float = 0.25) -> tuple[np.ndarray, list[np.ndarray]]:
    """The region's probes: (starts (N, 2), each start's path (K, 2)) for every cell at least
    `min_share` of it on the hair and off the face, the start being where a click there would
    begin (the image method, the default direction). Cells whose click gets no path (a stroke
    that stops at once) are left out: a click there is refused by the planner anyway. Each
    `sweep` moves the starts to another place in their cells (PROBE_OFFSETS, quarters of a cell),
    so that a cell's answer over sweeps speaks for more than one pixel of it."""
    usable = planner.mask & (True if planner.face is None else ~planner.face)
    h, w = usable.shape
    rows, cols = -(-h // cell_px), -(-w // cell_px)
    padded = np.zeros((rows * cell_px, cols * cell_px), bool)
    padded[:h, :w] = usable
    share = padded.reshape(rows, cell_px, cols, cell_px).mean(axis=(1, 3))
    starts, paths = [], []
    dx, dy = PROBE_OFFSETS[sweep % len(PROBE_OFFSETS)]
    for cell, start in sorted(cell_starts(usable, cell_px, (dx * cell_px, dy * cell_px)).items()):
        if share[cell] < min_share:
            continue
        try:
            points = planner.plan(start, "image").points
        except PlanError:
            continue
        starts.append(start)
        paths.append(np.asarray(points, np.float64))
    return np.array(starts, np.float64).reshape(-1, 2), paths
