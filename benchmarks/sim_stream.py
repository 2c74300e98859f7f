"""Benchmark of the live stream: frames per second of World.render at 640x480 on this machine."""

from __future__ import annotations

import time

from sim_world.style import HairStyle
from sim_world.world import World


def bench_render(
    seconds: float = 3.0, style: str = "medium-wavy", color: str = "brown", view: str = "left", seed: int = 0
) -> dict[str, float]:
    """Render a live stream (30 Hz timestamps) for `seconds` of wall time after the first frame.

    Returns first_frame_s (building and caching the view), frames, fps and ms_per_frame (wall
    clock), and cpu_ms_per_frame: this process's CPU time per frame, all threads summed, which
    other jobs on a shared machine do not inflate (1000 / cpu_ms_per_frame is the rate one
    otherwise idle core would reach)."""
    world = World(HairStyle.parse(style, color=color), seed=seed)
    start = time.perf_counter()
    world.render(view, 0.0)
    first = time.perf_counter() - start
    frames, start, cpu = 0, time.perf_counter(), time.process_time()
    while time.perf_counter() - start < seconds:
        frames += 1
        world.render(view, frames / 30.0)
    elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu
    return {
        "first_frame_s": first,
        "frames": float(frames),
        "fps": frames / elapsed,
        "ms_per_frame": 1000.0 * elapsed / frames,
        "cpu_ms_per_frame": 1000.0 * cpu / frames,
    }
