"""How neat the visible hair looks: the agreement of the hair's orientation within each cell.

Combed hair lies in parallel strands, so within a few centimetres of it the orientation field
(`structure_tensor.find_orientations`, per pixel) points one way; tangled or teased hair points
every way. Each cell of `cell_px` x `cell_px` pixels gets the mean resultant length of its hair
pixels' doubled angles, weighted by their coherence (the confidence of each angle):

    R = |sum w exp(2 i theta)| / sum w      (1: all parallel; about 0.35 for cells of a few strands
                                             pointing every way, tests/services/planner/test_hair_neatness.py)

The doubled angle makes theta and theta + pi the same direction. A wave or a curl bends the strands
within a cell too, so R measures parallel neighbours, not straightness: compare a person with
themselves over a session (before and after strokes), not one style with another. The score is
the mean R over the cells with enough hair, weighted by their hair pixels.

Measured against the simulator's ground truth (`python -m studies.camera_neatness`, 25 Dec):
across teasings 0 / 0.4 / 0.8 the score ranks the frames as the strands' misalignment does (rank
correlation +0.83 to +0.94 per style and view, medium-straight and long-wavy, from behind and
from the left), but the smaller change of one combing (3 passes of 8 strokes: misalignment 30.9 ->
26.3 degrees on teased medium-straight hair) it does not see: the score rose in 2 of the 6 frames
where the misalignment fell (from behind it fell, 0.778 -> 0.738; cells of 12-48 px, tensor windows
of 5 and 9 px, with and without the coherence weights all alike), and its mean over the cells
under the comb's swaths (nearly all the hair from behind) rose in 1. In one frame's cells (teased
medium-straight, from behind) the middle of the back looked more coherent after combing and the
sides, where strands splay out, less. Not yet fit to end a session.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.planner.structure_tensor import OrientationField

CELL_PX = 24  # about 2.5 cm of hair at the Kinect's 0.6-0.8 m from the head
MIN_HAIR_SHARE = 0.5  # a cell counts when at least this share of it is hair


@dataclass(frozen=True)
class Neatness:
    """score: the hair's neatness in [0, 1]; cells: (rows, cols) R per cell, NaN where too little
    hair; cell_px: the cells' size (cell (r, c) covers rows r*cell_px.. and columns c*cell_px..)."""

    score: float
    cells: np.ndarray
    cell_px: int

    def least_neat(self) -> tuple[int, int] | None:
        """The (x, y) pixel at the centre of the least neat cell, or None without hair."""
        if np.all(np.isnan(self.cells)):
            return None
        r, c = np.unravel_index(np.nanargmin(self.cells), self.cells.shape)
        return int(c * self.cell_px + self.cell_px // 2), int(r * self.cell_px + self.cell_px // 2)


def hair_neatness(field: OrientationField, hair: np.ndarray, cell_px: int = CELL_PX) -> Neatness:
    """Neatness of the hair pixels (`hair`, (H, W) bool) of one orientation field."""
    if field.theta.shape != hair.shape:
        raise ValueError(f"orientation field {field.theta.shape} and hair mask {hair.shape} differ in shape")
    rows, cols = hair.shape[0] // cell_px, hair.shape[1] // cell_px
    crop = (slice(0, rows * cell_px), slice(0, cols * cell_px))

    def per_cell(values: np.ndarray) -> np.ndarray:
        return values[crop].reshape(rows, cell_px, cols, cell_px).sum(axis=(1, 3))

    mask = hair.astype(bool)
    weight = np.where(mask, field.coherence, 0.0).astype(np.float64)
    doubled = 2.0 * field.theta.astype(np.float64)
    c, s, w = per_cell(weight * np.cos(doubled)), per_cell(weight * np.sin(doubled)), per_cell(weight)
    share = per_cell(mask.astype(np.float64)) / cell_px**2
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.hypot(c, s) / w
    counted = (share >= MIN_HAIR_SHARE) & (w > 0)
    cells = np.where(counted, r, np.nan)
    score = float(np.sum(cells[counted] * share[counted]) / np.sum(share[counted])) if counted.any() else float("nan")
    return Neatness(score, cells, cell_px)
