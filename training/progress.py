"""A one-line text progress bar for long loops (training epochs), with no dependency.

On a terminal it redraws in place; into a file or pipe it writes a line at every tenth of the
work, so logs stay short.
"""

from __future__ import annotations

import time
from typing import TextIO

BAR_WIDTH = 24


class ProgressBar:
    def __init__(self, label: str, total: int, stream: TextIO | None, unit: str = "img") -> None:
        self.label, self.total, self.stream, self.unit = label, max(total, 1), stream, unit
        self.done = 0
        self.images = 0
        self.started = time.perf_counter()
        self._interactive = bool(stream is not None and stream.isatty())
        self._next_report = 0.1

    def step(self, status: str, images: int = 0) -> None:
        """One unit of work done; `status` is shown after the bar (e.g. the running loss)."""
        self.done += 1
        self.images += images
        if self.stream is None:
            return
        fraction = self.done / self.total
        if not self._interactive and fraction < self._next_report and self.done < self.total:
            return
        self._next_report = fraction + 0.1
        filled = int(BAR_WIDTH * min(fraction, 1.0))
        rate = self.images / max(time.perf_counter() - self.started, 1e-9)
        line = (f"{self.label} [{'#' * filled}{'.' * (BAR_WIDTH - filled)}] {self.done}/{self.total} "
                f"{status} {rate:.1f} {self.unit}/s")
        self.stream.write(f"\r{line}" if self._interactive else f"{line}\n")
        self.stream.flush()

    def close(self) -> None:
        if self._interactive and self.stream is not None:
            self.stream.write("\n")
            self.stream.flush()
