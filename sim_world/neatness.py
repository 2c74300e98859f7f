"""Neatness of the hair, the ground truth that combing should improve.

- misalignment_deg: mean angle between the strands' local direction (the chord over ~3 cm, which
  spans a wave or a curl, so curl itself is not mess) and the groomed flow of the style there.
- aligned_fraction: the share of those chords within ALIGNED_DEG of the groomed flow.
- coherence: how parallel the strand segments sharing each 1 cm cell are (1 = all parallel),
  averaged over cells weighted by segment count.
"""

from __future__ import annotations

import numpy as np

from .flow_field import groomed_flow
from .head import Head
from .strands import Strands
from .style import HairStyle

ALIGNED_DEG = 30.0
CHORD_M = 0.03
CELL_M = 0.01


def neatness(head: Head, style: HairStyle, strands: Strands, rows: np.ndarray | None = None) -> dict[str, float]:
    """Neatness measures (see module doc) of all strands, or of the strands with indices `rows`."""
    pts = strands.points if rows is None else strands.points[rows]
    seg = float(np.median(strands.rest_len))
    w = int(np.clip(round(CHORD_M / max(seg, 1e-6)), 1, pts.shape[1] - 1))
    a, b = pts[:, :-w:w].reshape(-1, 3), pts[:, w::w].reshape(-1, 3)
    chord = b - a
    length = np.linalg.norm(chord, axis=1)
    ok = length > 1e-6
    chord, mid = chord[ok] / length[ok, None], 0.5 * (a[ok] + b[ok])
    flow = groomed_flow(head, style, mid)
    angle = np.degrees(np.arccos(np.clip((chord * flow).sum(1), -1.0, 1.0)))
    return {
        "misalignment_deg": float(angle.mean()),
        "aligned_fraction": float((angle < ALIGNED_DEG).mean()),
        "coherence": _coherence(pts),
    }


def _coherence(pts: np.ndarray) -> float:
    """Segment-count weighted mean over 1 cm cells of the largest eigenvalue of the mean t t^T,
    rescaled so that isotropic directions give 0 and parallel ones 1."""
    t = np.diff(pts, axis=1).reshape(-1, 3)
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-12)
    mid = (0.5 * (pts[:, 1:] + pts[:, :-1])).reshape(-1, 3)
    cell = np.floor(mid / CELL_M).astype(np.int64)
    _, inverse, counts = np.unique(cell, axis=0, return_inverse=True, return_counts=True)
    tensor = np.zeros((len(counts), 3, 3))
    np.add.at(tensor, inverse.reshape(-1), t[:, :, None] * t[:, None, :])
    busy = counts >= 3
    lam = np.linalg.eigvalsh(tensor[busy] / counts[busy, None, None])[:, -1]
    return float((((3.0 * lam - 1.0) / 2.0) * counts[busy]).sum() / counts[busy].sum())
