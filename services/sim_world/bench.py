"""Benchmark of the live stream: frames per second of World.render at 640x480 on this machine."""

from __future__ import annotations

import time

from .style import HairStyle
from .world import World


def bench_render(
    seconds: float = 3.0, style: str = "medium-wavy", color: str = "brown", view: str = "left", seed: int = 0
) -> dict[str, float]:
    """Render a live stream (30 Hz timestamps) for `seconds` of wall time after the first frame.

    Returns first_frame_s (building and caching the view), frames, fps and ms_per_frame."""
    world = World(HairStyle.parse(style, color=color), seed=seed)
    start = time.perf_counter()
    world.render(view, 0.0)
    first = time.perf_counter() - start
    frames, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        frames += 1
        world.render(view, frames / 30.0)
    elapsed = time.perf_counter() - start
    return {
        "first_frame_s": first,
        "frames": float(frames),
        "fps": frames / elapsed,
        "ms_per_frame": 1000.0 * elapsed / frames,
    }
