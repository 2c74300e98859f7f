"""Run a local image filter on horizontal strips in parallel threads, with reusable scratch memory.

Why: OpenCV's Sobel, box and morphology filters run single-threaded at 640x480 on these machines,
but they release the GIL, so threads on strips give close to a 2x speed-up on two cores. And a
fresh 1 MB array costs page faults on first touch (a first draft of the shock filter that
allocated every intermediate ran in 39 ms, and in 22 ms with glibc's MALLOC_MMAP_THRESHOLD_
raised so freed memory was reused), so hot paths write into `BufferPool` arrays kept between calls.

Exactness: a filter whose output at a pixel depends only on input rows within `halo` rows of it
gives the whole-image result. Each strip is computed with `halo` extra rows of real context on
either side, and only its own rows are kept; at the image's top and bottom the strip starts at the
true edge, so border handling is the filter's own.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor

import numpy as np


class BufferPool:
    """Named scratch arrays, reallocated only when a name is asked for with a new shape or dtype."""

    def __init__(self) -> None:
        self._arrays: dict[str, np.ndarray] = {}

    def get(self, name: str, shape: tuple[int, ...], dtype: type = np.float32) -> np.ndarray:
        arr = self._arrays.get(name)
        if arr is None or arr.shape != shape or arr.dtype != dtype:
            arr = np.empty(shape, dtype)
            self._arrays[name] = arr
        return arr


class Scratch:
    """One BufferPool per strip (strips run at the same time) plus one for whole-image arrays.

    Not thread-safe: give each thread that runs a filter its own Scratch.
    """

    def __init__(self) -> None:
        self.whole = BufferPool()
        self._strips: list[BufferPool] = []

    def strip(self, index: int) -> BufferPool:
        while len(self._strips) <= index:
            self._strips.append(BufferPool())
        return self._strips[index]


StripFilter = Callable[[np.ndarray, BufferPool], Sequence[np.ndarray]]

_pool: ThreadPoolExecutor | None = None
_pool_lock = threading.Lock()


def default_workers() -> int:
    """Threads to use: the CPUs this process may run on, at most 4 (beyond that, overhead wins)."""
    return max(1, min(4, len(os.sched_getaffinity(0))))


def _thread_pool(workers: int) -> ThreadPoolExecutor:
    global _pool
    with _pool_lock:
        if _pool is None or _pool._max_workers < workers:  # noqa: SLF001 - sizing check only
            _pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="row-strips")
        return _pool


def map_row_strips(
    fn: StripFilter,
    image: np.ndarray,
    halo: int,
    outputs: Sequence[np.ndarray],
    workers: int,
    scratch: Scratch,
) -> None:
    """Apply `fn` to strips of `image` and write its results into `outputs` (same rows as image).

    fn: takes a row slice of `image` (with up to `halo` context rows each side) and that strip's
        BufferPool, and returns one array per entry of `outputs`, each with the slice's rows.
    outputs: preallocated arrays whose first axis matches `image`'s; filled in place.
    """
    h = image.shape[0]
    n = max(1, min(workers, h // max(1, 4 * halo)))

    def run(k: int) -> None:
        r0, r1 = h * k // n, h * (k + 1) // n
        a0, a1 = max(0, r0 - halo), min(h, r1 + halo)
        for out, res in zip(outputs, fn(image[a0:a1], scratch.strip(k)), strict=True):
            out[r0:r1] = res[r0 - a0 : r1 - a0]

    if n == 1:
        run(0)
        return
    for future in [_thread_pool(n).submit(run, k) for k in range(n)]:
        future.result()
