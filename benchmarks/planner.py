"""Planner benchmark: per-frame orientation field and flow field, per-request paths and mesh baseline, timed.

`bench_planner()` returns a dict of rows and notes, the shape benchmarks.cli prints (`bench_command`
is the entry for its BENCHES table). Beside the fast shock filter and structure tensor it times
the straightforward reference filter (shock_filter_reference) and scikit-image's structure_tensor
(a benchmark-only extra: `pip install scikit-image`; skipped if missing), and reports the ratios.

Without inputs it uses a synthetic 640x480 frame: a head-sized sphere 0.8 m in front of a
Kinect-like camera, the upper part marked as hair, with streaks smeared along a wavy field.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable
from dataclasses import asdict

import cv2
import numpy as np

from common.geometry import KINECT_V1_K
from services.planner.frame_planner import DEFAULT_PATH_PARAMS, DepthView, FramePlanner
from services.planner.mesh_baseline import build_hair_mesh
from services.planner.path_integrator import FlowField
from services.planner.plan_result import PlanError
from services.planner.row_strips import Scratch, default_workers
from services.planner.shock_filter import shock_filter, shock_filter_reference
from services.planner.structure_tensor import K_E, find_orientations, orientation_from_tensor

TARGETS_MS = {"orientation_field": 25.0, "path_image": 2.0}


def synthetic_frame(seed: int = 0) -> tuple[np.ndarray, np.ndarray, DepthView]:
    """(rgb (480, 640, 3) uint8, hair mask (480, 640) bool, depth) of a sphere of radius 0.09 m."""
    h, w = 480, 640
    rng = np.random.default_rng(seed)
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
    theta = np.pi / 2 + 0.5 * np.sin(2 * np.pi * ys / 90.0 + xs / 80.0)
    # Smear noise along the field (a few steps of line-integral averaging) to get hair streaks.
    noise = rng.uniform(0, 255, (h, w)).astype(np.float32)
    acc = noise.copy()
    for t in range(1, 8):
        for sign in (-1, 1):
            mx = xs + sign * t * np.cos(theta).astype(np.float32)
            my = ys + sign * t * np.sin(theta).astype(np.float32)
            acc += cv2.remap(noise, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    grey = cv2.normalize(acc, None, 30, 220, cv2.NORM_MINMAX).astype(np.uint8)
    rgb = np.stack([grey, (grey * 0.8).astype(np.uint8), (grey * 0.6).astype(np.uint8)], axis=2)
    # Ray-sphere depth: centre on the optical axis at 0.8 m.
    rx, ry = (xs - KINECT_V1_K[0, 2]) / KINECT_V1_K[0, 0], (ys - KINECT_V1_K[1, 2]) / KINECT_V1_K[1, 1]
    a, zc, radius = rx * rx + ry * ry + 1.0, 0.8, 0.09
    disc = zc * zc - a * (zc * zc - radius * radius)
    depth = np.where(disc > 0, (zc - np.sqrt(np.maximum(disc, 0))) / a, 0.0).astype(np.float32)
    mask = (depth > 0) & (ys < KINECT_V1_K[1, 2] + 30)
    return rgb, mask, DepthView(depth_m=depth, k=KINECT_V1_K)


def _time_ms(fn: Callable[[], object], repeats: int) -> dict[str, float]:
    fn()  # warm-up: first calls pay for imports, thread start-up and memory
    samples = []
    for _ in range(repeats):
        began = time.perf_counter()
        fn()
        samples.append((time.perf_counter() - began) * 1e3)
    return {"median": float(np.median(samples)), "p90": float(np.percentile(samples, 90))}


def _skimage_orientation(grey: np.ndarray) -> Callable[[], object] | None:
    try:
        from skimage.feature import structure_tensor
    except ImportError:
        return None
    sigma = K_E / np.sqrt(12.0)  # the Gaussian with the box window's standard deviation

    def run() -> object:
        j11, j12, j22 = structure_tensor(grey, sigma=sigma, order="xy")
        return orientation_from_tensor(j11, j12, j22)

    return run


def bench_planner(
    repeats: int = 20,
    n_starts: int = 50,
    seed: int = 0,
    frame: tuple[np.ndarray, np.ndarray, DepthView | None] | None = None,
) -> dict:
    """Time the planner on `frame` (rgb, mask, depth), default synthetic_frame(seed).

    Returns {"rows": [...], "notes": [...], "ratios": {...}, "meets_targets": {...}} in the shape
    benchmarks.cli prints; times in milliseconds, medians and 90th percentiles.
    """
    load_before = os.getloadavg()[0]
    rgb, mask, depth = synthetic_frame(seed) if frame is None else frame
    grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    grey_f = grey.astype(np.float32)
    scratch = Scratch()
    per_frame = {
        "orientation_field": _time_ms(
            lambda: find_orientations(shock_filter(grey, scratch=scratch), scratch=scratch), repeats
        ),
        "shock_filter": _time_ms(lambda: shock_filter(grey, scratch=scratch), repeats),
        "shock_filter_1_thread": _time_ms(lambda: shock_filter(grey, workers=1, scratch=scratch), repeats),
        "shock_filter_reference": _time_ms(lambda: shock_filter_reference(grey), repeats),
        "structure_tensor": _time_ms(lambda: find_orientations(grey_f, scratch=scratch), repeats),
    }
    skimage_run = _skimage_orientation(grey_f)
    if skimage_run is not None:
        per_frame["skimage_structure_tensor"] = _time_ms(skimage_run, repeats)

    planner = FramePlanner(rgb, mask, depth)
    per_frame["flow_field"] = _time_ms(lambda: FlowField.from_orientation(planner.orientation, planner.mask), repeats)
    rng = np.random.default_rng(seed)
    rows, cols = np.nonzero(planner.mask)
    picks = rng.choice(len(rows), size=min(n_starts, len(rows)), replace=False)
    starts = [(float(cols[i]), float(rows[i])) for i in picks]
    per_request = {f"path_{m}": _per_request(planner, starts, m) for m in DEFAULT_PATH_PARAMS}
    if depth is not None:
        mesh_args = (depth.depth_m, planner.mask, depth.k, depth.t_base_cam)
        per_frame["mesh_build"] = _time_ms(
            lambda: build_hair_mesh(*mesh_args, **asdict(planner.mesh_params)), max(3, repeats // 4)
        )
        per_request["path_mesh"] = _per_request(planner, starts, "mesh")

    ratios = {
        "shock_filter_reference / shock_filter": _ratio(per_frame, "shock_filter_reference", "shock_filter")
    }
    if skimage_run is not None:
        ratios["skimage structure_tensor / structure_tensor"] = _ratio(
            per_frame, "skimage_structure_tensor", "structure_tensor"
        )
    table = [_row(name, t, "frame") for name, t in per_frame.items()]
    table += [_row(name, t, "request") for name, t in per_request.items()]
    timings = {**per_frame, **per_request}
    notes = [
        f"{rgb.shape[1]}x{rgb.shape[0]}, {int(planner.mask.sum())} hair px, {len(starts)} start points; "
        f"{len(os.sched_getaffinity(0))} CPUs, {default_workers()} filter threads; "
        f"load average {load_before:.2f} before, {os.getloadavg()[0]:.2f} after (other work skews times)",
        *(f"ratio {name}: {value:.1f}x" for name, value in ratios.items()),
    ]
    if skimage_run is None:
        notes.append("scikit-image not installed: its structure tensor was not timed")
    return {
        "rows": table,
        "notes": notes,
        "ratios": ratios,
        "meets_targets": {k: timings[k]["median"] <= v for k, v in TARGETS_MS.items()},
    }


def bench_command(args: argparse.Namespace) -> dict:
    """Entry point for benchmarks.cli's BENCHES table (`hairbot bench planner`)."""
    return bench_planner()


def _row(name: str, t: dict[str, float], per: str) -> dict[str, object]:
    target = TARGETS_MS.get(name)
    row: dict[str, object] = {"step": name, "per": per, "median_ms": t["median"], "p90_ms": t["p90"]}
    row["target_ms"] = "" if target is None else f"<= {target:g}"
    row["failed_starts"] = t.get("failed", "")
    return row


def _per_request(planner: FramePlanner, starts: list[tuple[float, float]], method: str) -> dict[str, float]:
    samples, failed = [], 0
    for start in starts:
        try:
            samples.append(planner.plan(start, method=method).elapsed_s * 1e3)
        except PlanError:  # a failed start is counted, not timed
            failed += 1
    if not samples:
        return {"median": float("nan"), "p90": float("nan"), "failed": failed}
    return {"median": float(np.median(samples)), "p90": float(np.percentile(samples, 90)), "failed": failed}


def _ratio(timings: dict[str, dict[str, float]], slow: str, fast: str) -> float:
    return timings[slow]["median"] / timings[fast]["median"]
