"""Speed of the segmenter on this machine: the network alone at several input sizes, the
refinement alone, and a whole frame (640x480 colour + depth in, refined mask and plane out).

Pure functions returning rows; `hairbot bench segmenter` prints them. Torch runs on
`threads` CPU threads (the running system shares 2 cores between all services). Speed does not
depend on the weights' values, so without a weights file a randomly initialised network is
timed; the refinement is then timed on a synthetic head scene's mask, since a random network's
mask is not a realistic workload for it.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import torch

from services.segmenter.model import HairSegNet, ModelConfig, prepare_for_inference
from services.segmenter.refinement import refine_mask
from services.segmenter.segment import Segmenter

FRAME_SIZE = (640, 480)
KINECT_K = np.array([[525.0, 0.0, 319.5], [0.0, 525.0, 239.5], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class BenchRow:
    what: str
    frames_per_s: float
    p50_ms: float
    p95_ms: float


def _time(name: str, work: Callable[[], object], frames: int, warmup: int = 10) -> BenchRow:
    for _ in range(warmup):
        work()
    times = []
    for _ in range(frames):
        started = time.perf_counter()
        work()
        times.append(time.perf_counter() - started)
    ms = 1e3 * np.array(times)
    return BenchRow(name, 1e3 / float(ms.mean()), float(np.percentile(ms, 50)), float(np.percentile(ms, 95)))


def synthetic_scene(seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A 640x480 head seen from behind: (rgb uint8, depth uint16 mm, hair probability float32).
    Hair: a brown sphere cap at ~0.8 m; skin-coloured neck below it; wall at 1.8 m; the
    probability is the hair mask, blurred, with a band at the left edge missed, as a network's."""
    rng = np.random.default_rng(seed)
    width, height = FRAME_SIZE
    ys, xs = np.mgrid[0:height, 0:width].astype(np.float32)
    rgb = np.full((height, width, 3), (200, 200, 190), np.uint8)
    depth = np.full((height, width), 1800, np.uint16)
    radius = 170.0  # pixels; ~0.26 m at 0.8 m with fx = 525
    r2 = ((xs - 320) ** 2 + (ys - 220) ** 2) / radius**2
    hair = r2 < 1.0
    neck = (np.abs(xs - 320) < 70) & (ys > 330)
    rgb[neck] = (205, 160, 130)
    depth[neck] = 850
    rgb[hair] = np.clip(np.array([110, 70, 40]) + rng.normal(0, 12, (hair.sum(), 3)), 0, 255).astype(np.uint8)
    depth[hair] = (800 - 130 * np.sqrt(1.0 - r2[hair])).astype(np.uint16)
    probability = cv2.GaussianBlur(hair.astype(np.float32), (0, 0), 3.0)
    probability[:, :180] *= 0.4
    return rgb, depth, probability


def run_benchmark(
    input_sizes: Sequence[tuple[int, int]] = ((160, 120), (224, 168), (320, 240)),
    weights: Path | None = None,
    threads: int = 2,
    frames: int = 100,
) -> list[BenchRow]:
    """Network alone per input size, refinement alone, then whole frames at each input size."""
    torch.set_num_threads(threads)
    device = torch.device("cpu")
    rgb, depth, probability = synthetic_scene()
    rows = []
    for width, height in input_sizes:
        network = prepare_for_inference(HairSegNet(ModelConfig(input_width=width, input_height=height)),
                                        (width, height), device)
        x = torch.rand(1, 3, height, width).contiguous(memory_format=torch.channels_last)

        def infer(network: torch.jit.ScriptModule = network, x: torch.Tensor = x) -> None:
            with torch.inference_mode():
                network(x)

        rows.append(_time(f"network {width}x{height}", infer, frames))
    rows.append(_time("refinement 640x480 (with depth)", lambda: refine_mask(probability, rgb, depth, 0.001), frames))
    for width, height in input_sizes:
        if weights is not None:
            segmenter = Segmenter.from_weights(weights, device=device, input_size=(width, height))
        else:
            model = HairSegNet(ModelConfig(input_width=width, input_height=height))
            segmenter = Segmenter(model, input_size=(width, height), device=device)
        stamp = iter(range(0, 10**12, 33_000_000))
        label = "trained" if weights is not None else "random weights"
        rows.append(_time(f"frame 640x480, network {width}x{height} ({label})",
                          lambda s=segmenter: s.segment_frame(rgb, next(stamp), depth, KINECT_K), frames))
    return rows


def format_table(rows: Sequence[BenchRow]) -> str:
    lines = [f"{'what':<52} {'frames/s':>9} {'p50 ms':>8} {'p95 ms':>8}"]
    lines += [f"{r.what:<52} {r.frames_per_s:>9.1f} {r.p50_ms:>8.2f} {r.p95_ms:>8.2f}" for r in rows]
    return "\n".join(lines)
