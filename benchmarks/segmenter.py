"""`hairbot bench segmenter`: speed of the segmenter on this machine. The network alone at
several input sizes, the refinement alone, and whole frames (640x480 colour + depth in, refined
mask and hair plane out), each timed for `--seconds`.

Torch runs on 2 and on 1 CPU threads: the running system shares 2 cores between all services,
and on a busy machine one thread has the steadier latency (two threads wait on each other at
every operation when the other core is taken). Speed does not depend on the weights' values:
without the shipped weights a randomly initialised network is timed, and the refinement alone is
timed on a synthetic head scene's mask, a realistic workload that a random network's mask is not.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import cv2
import numpy as np
import torch

from common.geometry import KINECT_V1_K
from services.segmenter.model import (
    DEFAULT_INPUT_SIZE,
    DEFAULT_WEIGHTS_PATH,
    HairSegNet,
    ModelConfig,
    prepare_for_inference,
)
from services.segmenter.refinement import refine_mask
from services.segmenter.segment import Segmenter

FRAME_SIZE = (640, 480)
INPUT_SIZES = ((160, 120), (192, 144), (224, 168), (320, 240))
WARMUP_S = 0.5


def timed(what: str, threads: int, work: Callable[[], object], seconds: float) -> dict:
    """Run `work` repeatedly for `seconds` after a warm-up (up to 0.5 s); one table row, in ms."""
    torch.set_num_threads(threads)
    for clock in (min(WARMUP_S, seconds), seconds):
        times = []
        end = time.perf_counter() + clock
        while time.perf_counter() < end or not times:
            started = time.perf_counter()
            work()
            times.append(time.perf_counter() - started)
    ms = 1e3 * np.array(times)
    return {"what": what, "threads": threads, "frames_per_s": 1e3 / float(ms.mean()),
            "p50_ms": float(np.percentile(ms, 50)), "p95_ms": float(np.percentile(ms, 95)), "frames": len(ms)}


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


def bench_segmenter(args: argparse.Namespace) -> dict:
    """Rows and notes for `hairbot bench segmenter` (args.seconds: length of each timed run)."""
    device = torch.device("cpu")
    rgb, depth, probability = synthetic_scene()
    trained = DEFAULT_WEIGHTS_PATH.is_file()
    rows = []
    for width, height in INPUT_SIZES:
        network = prepare_for_inference(HairSegNet(ModelConfig(input_width=width, input_height=height)),
                                        (width, height), device)
        x = torch.rand(1, 3, height, width).contiguous(memory_format=torch.channels_last)

        def infer(network: torch.nn.Module = network, x: torch.Tensor = x) -> None:
            with torch.inference_mode():
                network(x)

        rows += [timed(f"network {width}x{height}", threads, infer, args.seconds) for threads in (2, 1)]
    # The refinement is OpenCV and numpy: its row's thread count is OpenCV's.
    rows.append(timed("refinement 640x480, with depth", cv2.getNumThreads(),
                      lambda: refine_mask(probability, rgb, depth, 0.001), args.seconds))
    if trained:
        segmenter = Segmenter.from_weights(DEFAULT_WEIGHTS_PATH, device=device)
    else:
        segmenter = Segmenter(HairSegNet(), input_size=DEFAULT_INPUT_SIZE, device=device)
    width, height = segmenter.input_size
    stamps = iter(range(0, 2**62, 33_333_333))
    for threads in (2, 1):
        rows.append(timed(f"frame 640x480, network {width}x{height}", threads,
                          lambda: segmenter.segment_frame(rgb, next(stamps), depth, KINECT_V1_K), args.seconds))
    if trained and segmenter.upsampling is not None:
        outlined = Segmenter.from_weights(DEFAULT_WEIGHTS_PATH, device=device, outline=True)
        if outlined.outline is not None:
            rows.append(timed(f"frame 640x480, network {width}x{height}, outline refiner", 1,
                              lambda: outlined.segment_frame(rgb, next(stamps), depth, KINECT_V1_K), args.seconds))
    notes = [
        "frame: resize, network, smoothing, upsampling, refinement and hair plane, one thread of Python; "
        "the outline refiner is off by default ([segmenter] outline)",
        f"weights: {'shipped' if trained else 'random (no shipped weights yet): frame rows refine a random mask'}",
        "the machine may be shared: rerun, and compare rows of one run only",
    ]
    return {"rows": rows, "notes": notes}
