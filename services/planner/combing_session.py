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
under a swath and not near a refused start, the least neat first, at the pixel nearest the cell's
centre that lies `edge_margin_px` inside the hair (a start at the hair's edge puts half the comb
over skin, and the first `hairbot bench session` had 8-24 of its picks refused per style, clicks
20 px inside the hair 0-13). The planner (planning_desk.py) traces the flow up from there by half a stroke and
starts the stroke at that point, so that the stroke runs through the cell rather than from it and
starts higher on the head (strokes near the neck are the ones out of reach). A pick whose stroke
cannot be traced, or is shorter than `min_stroke_share` of the longest (it runs onto the face, or
off the hair), counts as refused and the next is tried.

Where the can-start region (path/region) said yes to some starts, the session picks among those
instead (`checked_picks`), as checked and without tracing up the flow: the start whose path would
comb the least neat hair not yet combed. The first `hairbot bench session` with the region ended
every style's session after 0-5 strokes, "no start point is left": the picks of least neat cells
had mostly fallen in cells the region refused.

The end: after `max_strokes` strokes done; when the arm stopped a stroke (a STOP, a force limit:
the person or the arm said stop, so the session does not carry on by itself); when
`target_combed` of the hair in view lies under swaths; when `patience` strokes in a row improved
nothing (the neatness rose by less than `min_gain` and the combed share by less than
`min_new_combed`: the camera's neatness alone barely sees one combing, hair_neatness.py); when the
arm could not comb `max_refused_in_row` picks in a row; or when no cell is left to pick.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from services.planner.hair_neatness import Neatness
from services.planner.start_grid import cell_starts


@dataclass(frozen=True)
class SessionSettings:
    comb_width_m: float = 0.05  # the comb's swath across the hair
    refused_radius_px: float = 20.0  # no start is picked this close to one that was refused
    edge_margin_px: int = 20  # starts at least this far inside the hair (about half the comb's width at 0.7 m)
    target_combed: float = 0.9  # this share of the hair in view under swaths ends the session
    patience: int = 3  # this many strokes in a row that improve nothing end it: gaining less than
    min_gain: float = 0.002  # in neatness score (0..1), and adding less than
    min_new_combed: float = 0.02  # of the hair in view to what is combed
    min_stroke_share: float = 0.5  # a pick whose stroke is shorter than this share of the longest is passed over
    picks_per_request: int = 40  # start points one request may try before it says none is left
    max_refused_in_row: int = 12  # the arm could not comb this many picks in a row: the rest is out of its reach
    band_px: int = 60  # checked starts are taken from the top down, in bands of rows this tall
    # Within a band, of the checked starts whose paths are worth at least this share of the best
    # one's, the nearest to the last stroke's start first: the arm's moves between strokes are
    # most of a session's time, and a session that jumped across the head took 15-18 s a stroke
    # where clicks down one column took 7-9 s (short-straight, 25 Dec).
    near_share: float = 0.8


@dataclass
class CombingSession:
    session_id: str
    max_strokes: int
    settings: SessionSettings = field(default_factory=SessionSettings)
    swaths: np.ndarray | None = None  # (H, W) bool: combed so far
    refused: list[tuple[float, float]] = field(default_factory=list)
    neatness: list[float] = field(default_factory=list)
    combed: list[float] = field(default_factory=lambda: [0.0])  # the combed share at the start, then after each stroke done
    strokes_done: int = 0
    refused_in_row: int = 0
    last_start: tuple[float, float] | None = None  # where the last stroke done started (pixels)
    ended: str = ""  # why it ended; empty while it runs
    _answered: dict[str, tuple[np.ndarray, int, tuple[float, float]]] = field(default_factory=dict)

    def begin(self, score: float) -> None:
        """The neatness when the session began (once)."""
        if not self.neatness:
            self.neatness.append(score)

    def answered(self, path_id: str, points: np.ndarray, width_px: int, pick: tuple[float, float]) -> None:
        """A path this session was given: its pixels (N, 2), its swath's width and the pick it was
        planned for (refused there if the arm cannot comb it)."""
        self._answered[path_id] = (np.asarray(points, dtype=np.float64), max(1, int(width_px)), pick)

    def record(self, path_id: str, outcome: str, score: float, hair: np.ndarray) -> None:
        """How the stroke of an earlier answer ended ("done", "stopped", "refused", "skipped"), with
        the neatness and the hair mask (H, W) now; an unknown path id (not this session's, or told
        twice) changes nothing."""
        if path_id not in self._answered:
            return
        points, width_px, pick = self._answered.pop(path_id)
        if outcome == "done":
            if self.swaths is None or self.swaths.shape != hair.shape:
                self.swaths = np.zeros(hair.shape, bool)
            drawn = self.swaths.view(np.uint8)
            cv2.polylines(drawn, [np.round(points).astype(np.int32)], False, 1, width_px)
            self.strokes_done += 1
            self.last_start = float(points[0][0]), float(points[0][1])
            self.neatness.append(score)
            self.combed.append(self.combed_share(hair))
            self.refused_in_row = 0
        elif outcome == "stopped":
            self.ended = "the arm stopped a stroke, so the session stopped too; start a new one to go on"
        elif outcome in ("refused", "skipped"):
            self.refused.append(pick)
            self.refused_in_row += outcome == "refused"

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
        if self.refused_in_row >= self.settings.max_refused_in_row:
            return f"the arm could not comb the last {self.refused_in_row} strokes picked: the rest of the hair in view is out of its reach"
        combed = self.combed_share(hair)
        if combed >= self.settings.target_combed:
            return f"{100 * combed:.0f} % of the hair in view is combed"
        n = self.settings.patience
        gains, spread = np.diff(self.neatness)[-n:], np.diff(self.combed)[-n:]
        if len(gains) >= n and np.all(gains < self.settings.min_gain) and np.all(spread < self.settings.min_new_combed):
            return f"the last {n} strokes made the hair look no neater and combed little that was not combed before"
        return ""

    def picks(self, neat: Neatness, hair: np.ndarray, face: np.ndarray | None) -> list[tuple[float, float]]:
        """Start points to try, least neat cell first: on the hair, off the face, not combed, not
        near a refused start."""
        cells = neat.cells
        rows, cols = np.nonzero(~np.isnan(cells))
        order = np.lexsort((rows, cells[rows, cols]))  # least neat first; the higher cell among equals
        margin = self.settings.edge_margin_px  # the comb is as wide as a few cells: keep it on the hair
        inner = cv2.erode(hair.astype(np.uint8), np.ones((2 * margin + 1, 2 * margin + 1), np.uint8)).astype(bool)
        nearest = cell_starts(inner & (True if face is None else ~face), neat.cell_px)
        out = []
        for k in order:
            if (start := nearest.get((int(rows[k]), int(cols[k])))) is None:
                continue
            x, y = start
            if self.swaths is not None and self.swaths.shape == hair.shape and self.swaths[int(y), int(x)]:
                continue
            if any((x - rx) ** 2 + (y - ry) ** 2 < self.settings.refused_radius_px**2 for rx, ry in self.refused):
                continue
            out.append((x, y))
        return out

    def checked_picks(self, neat: Neatness, hair: np.ndarray, starts: np.ndarray, paths: list[np.ndarray]) -> list[tuple[float, float]]:
        """Of the starts the can-start region said yes to ((N, 2), each with the path traced from it
        on the region's frame), the highest band of `band_px` rows first (hair is combed from the
        top down: the bench's sessions that went for the least neat hair anywhere made long and
        curly hair messier than clicks from the top down), and within a band those whose paths
        would comb the least neat hair not yet combed: a path's worth is the mean of (1 - neatness)
        over its points on cells with hair, counting points under the swaths as nothing; one with
        over half its points under them, or that starts near a refused start, is left out. After a
        stroke, those within `near_share` of the band's best worth go first, nearest to where the
        last stroke started."""
        scored = []
        c = neat.cell_px
        rows, cols = neat.cells.shape
        for (x, y), path in zip(np.asarray(starts, np.float64), paths):
            if any((x - rx) ** 2 + (y - ry) ** 2 < self.settings.refused_radius_px**2 for rx, ry in self.refused):
                continue
            r, k = (np.asarray(path)[:, 1] // c).astype(int), (np.asarray(path)[:, 0] // c).astype(int)
            inside = (r >= 0) & (r < rows) & (k >= 0) & (k < cols)
            if not inside.any():
                continue
            mess = 1.0 - neat.cells[r[inside], k[inside]]
            if self.swaths is not None and self.swaths.shape == hair.shape:
                h, w = hair.shape
                px = np.clip(np.round(np.asarray(path)[inside]).astype(int), [0, 0], [w - 1, h - 1])
                combed = self.swaths[px[:, 1], px[:, 0]]
                if combed.mean() > 0.5:
                    continue
                mess = np.where(combed, 0.0, mess)
            if np.isfinite(mess).any():
                scored.append((float(y) // self.settings.band_px, -float(np.nanmean(mess)), float(y), (float(x), float(y))))
        scored.sort()
        if self.last_start is None:
            return [start for *_, start in scored]
        lx, ly = self.last_start
        best: dict[float, float] = {}
        for band, worth, *_ in scored:
            best.setdefault(band, -worth)  # sorted: a band's first is its best

        def order(k: int) -> tuple:
            band, worth, _, (x, y) = scored[k]
            close = -worth >= self.settings.near_share * best[band]
            return band, not close, float(np.hypot(x - lx, y - ly)) if close else float(k)

        return [scored[k][-1] for k in sorted(range(len(scored)), key=order)]

    def summary(self, hair: np.ndarray) -> str:
        """What the session did, in plain words."""
        words = f"{self.strokes_done} stroke{'s' if self.strokes_done != 1 else ''} done"
        if len(self.neatness) >= 2:
            words += f"; neatness {self.neatness[0]:.3f} -> {self.neatness[-1]:.3f}"
        words += f"; {100 * self.combed_share(hair):.0f} % of the hair in view combed"
        if self.refused:
            words += f"; {len(self.refused)} start point{'s' if len(self.refused) != 1 else ''} the arm could not comb or you skipped"
        return words
