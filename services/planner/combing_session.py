"""A combing session: the planner picks each stroke's start point, where the hair looks least neat
and is not yet combed, and says when the session is over.

Whoever runs the session (the page, or `hairbot session`) asks for the next stroke
(`session/request`); the answer is a path, exactly as for a click, and all that follows is the
single stroke's flow: the trajectory service previews it, the person (or the accept they gave for
each stroke of this session) accepts that exact preview, the driver checks it again. Nothing here
accepts or moves anything.

What a session keeps, from what each request says of the previous answer:
- the swaths of the strokes done: each path's pixels drawn as wide as the comb at their depth;
- the start points the arm could not comb, or the person skipped: none is picked again within
  `refused_radius_px`;
- the camera's neatness score (hair_neatness.py) when it began and after each stroke done.

The pick: among the cells of the latest frame's neatness grid with enough hair, off the face, not
under a swath and not near a refused start, the least neat first; the start is the hair pixel
nearest the cell's centre. A pick the frame's own planner cannot trace (the flow runs straight onto
the face, say) counts as refused and the next is tried.

The end: after `max_strokes` strokes done; when the arm stopped a stroke (a STOP, a force limit:
the person or the arm said stop, so the session does not carry on by itself); when
`target_combed` of the hair in view lies under swaths; when `patience` strokes in a row raised the
neatness by less than `min_gain`; or when no cell is left to pick.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from services.planner.hair_neatness import Neatness


@dataclass(frozen=True)
class SessionSettings:
    comb_width_m: float = 0.05  # the comb's swath across the hair
    refused_radius_px: float = 20.0  # no start is picked this close to one that was refused
    target_combed: float = 0.9  # this share of the hair in view under swaths ends the session
    patience: int = 3  # this many strokes in a row gaining less than min_gain end it
    min_gain: float = 0.002  # in neatness score (0..1)
    picks_per_request: int = 40  # start points one request may try before it says none is left


@dataclass
class CombingSession:
    session_id: str
    max_strokes: int
    settings: SessionSettings = field(default_factory=SessionSettings)
    swaths: np.ndarray | None = None  # (H, W) bool: combed so far
    refused: list[tuple[float, float]] = field(default_factory=list)
    neatness: list[float] = field(default_factory=list)
    strokes_done: int = 0
    ended: str = ""  # why it ended; empty while it runs
    _answered: dict[str, tuple[np.ndarray, int, tuple[float, float]]] = field(default_factory=dict)

    def begin(self, score: float) -> None:
        """The neatness when the session began (once)."""
        if not self.neatness:
            self.neatness.append(score)

    def answered(self, path_id: str, points: np.ndarray, width_px: int, start: tuple[float, float]) -> None:
        """A path this session was given: its pixels (N, 2), its swath's width and its start."""
        self._answered[path_id] = (np.asarray(points, dtype=np.float64), max(1, int(width_px)), start)

    def record(self, path_id: str, outcome: str, score: float, shape: tuple[int, int]) -> None:
        """How the stroke of an earlier answer ended ("done", "stopped", "refused", "skipped"), with
        the neatness now; an unknown path id (not this session's, or told twice) changes nothing."""
        if path_id not in self._answered:
            return
        points, width_px, start = self._answered.pop(path_id)
        if outcome == "done":
            if self.swaths is None or self.swaths.shape != shape:
                self.swaths = np.zeros(shape, bool)
            drawn = self.swaths.view(np.uint8)
            cv2.polylines(drawn, [np.round(points).astype(np.int32)], False, 1, width_px)
            self.strokes_done += 1
            self.neatness.append(score)
        elif outcome == "stopped":
            self.ended = "the arm stopped a stroke, so the session stopped too; start a new one to go on"
        elif outcome in ("refused", "skipped"):
            self.refused.append(start)

    def combed_share(self, hair: np.ndarray) -> float:
        """The share of the hair pixels (`hair`, (H, W) bool) that lie under the swaths."""
        if self.swaths is None or self.swaths.shape != hair.shape or not hair.any():
            return 0.0
        return float((self.swaths & hair).sum() / hair.sum())

    def end_reason(self, hair: np.ndarray) -> str:
        """Why the session should end now, or empty."""
        if self.ended:
            return self.ended
        if self.strokes_done >= self.max_strokes:
            return f"{self.strokes_done} strokes done, as many as the session was to have"
        combed = self.combed_share(hair)
        if combed >= self.settings.target_combed:
            return f"{100 * combed:.0f} % of the hair in view is combed"
        gains = np.diff(self.neatness)[-self.settings.patience:]
        if len(gains) >= self.settings.patience and np.all(gains < self.settings.min_gain):
            return f"the last {self.settings.patience} strokes made the hair look no neater"
        return ""

    def picks(self, neat: Neatness, hair: np.ndarray, face: np.ndarray | None) -> list[tuple[float, float]]:
        """Start points to try, least neat cell first: on the hair, off the face, not combed, not
        near a refused start."""
        cells = neat.cells
        rows, cols = np.nonzero(~np.isnan(cells))
        order = np.lexsort((rows, cells[rows, cols]))  # least neat first; the higher cell among equals
        ys, xs = np.nonzero(hair & (True if face is None else ~face))
        if len(xs) == 0:
            return []
        out = []
        c = neat.cell_px
        for k in order:
            r, q = rows[k], cols[k]
            inside = (ys >= r * c) & (ys < (r + 1) * c) & (xs >= q * c) & (xs < (q + 1) * c)
            if not inside.any():
                continue
            cy, cx = r * c + c / 2, q * c + c / 2
            j = np.flatnonzero(inside)[np.argmin((xs[inside] - cx) ** 2 + (ys[inside] - cy) ** 2)]
            x, y = float(xs[j]), float(ys[j])
            if self.swaths is not None and self.swaths.shape == hair.shape and self.swaths[int(y), int(x)]:
                continue
            if any((x - rx) ** 2 + (y - ry) ** 2 < self.settings.refused_radius_px**2 for rx, ry in self.refused):
                continue
            out.append((x, y))
        return out

    def summary(self, hair: np.ndarray) -> str:
        """What the session did, in plain words."""
        words = f"{self.strokes_done} stroke{'s' if self.strokes_done != 1 else ''} done"
        if len(self.neatness) >= 2:
            words += f"; neatness {self.neatness[0]:.3f} -> {self.neatness[-1]:.3f}"
        words += f"; {100 * self.combed_share(hair):.0f} % of the hair in view combed"
        if self.refused:
            words += f"; {len(self.refused)} start point{'s' if len(self.refused) != 1 else ''} the arm could not comb or you skipped"
        return words
