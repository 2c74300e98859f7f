"""Shared helpers: a tiny simulated-world folder of synthetic "hair" blobs, written to disk in the
layout `hairbot sim dataset` writes (so the tests read it through the real loader)."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

STYLES = ("straight", "curly")


@pytest.fixture(scope="session", autouse=True)
def one_torch_thread() -> None:
    # The machine is shared: with other jobs busy, two torch threads ran tiny training 5x slower
    # than one (threads wait on each other at every op).
    torch.set_num_threads(1)


def blob_image(rng: np.random.Generator, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """A reddish-brown ellipse ("hair") on a noisy blue-green background: (rgb uint8, mask bool)."""
    width, height = size
    mask = np.zeros((height, width), np.uint8)
    centre = (int(rng.integers(width // 4, 3 * width // 4)), int(rng.integers(height // 4, 3 * height // 4)))
    axes = (int(rng.integers(width // 6, width // 3)), int(rng.integers(height // 6, height // 3)))
    cv2.ellipse(mask, centre, axes, float(rng.uniform(0, 180)), 0, 360, 1, -1)
    rgb = np.empty((height, width, 3), np.float32)
    rgb[:] = rng.uniform([20, 90, 90], [80, 200, 200])
    rgb[mask > 0] = rng.uniform([120, 40, 20], [200, 90, 50])
    rgb += rng.normal(0, 10, rgb.shape)
    return np.clip(rgb, 0, 255).astype(np.uint8), mask > 0


def write_sim_folder(root: Path, n_train: int, n_test: int, size: tuple[int, int] = (96, 72), seed: int = 0) -> Path:
    """The layout `hairbot sim dataset` writes: index.jsonl, one folder per sample."""
    rng = np.random.default_rng(seed)
    lines = []
    for i in range(n_train + n_test):
        rgb, mask = blob_image(rng, size)
        split = "train" if i < n_train else "test"
        folder = root / split / f"{i:06d}"
        folder.mkdir(parents=True)
        cv2.imwrite(str(folder / "rgb.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        cv2.imwrite(str(folder / "mask.png"), mask.astype(np.uint8) * 255)
        lines.append(json.dumps({"dir": f"{split}/{i:06d}", "style": STYLES[i % 2], "color": "brown",
                                 "view": "left", "split": split}))
    (root / "index.jsonl").write_text("\n".join(lines) + "\n")
    return root


@pytest.fixture
def sim_dir(tmp_path: Path) -> Path:
    return write_sim_folder(tmp_path / "sim", n_train=24, n_test=8)


@pytest.fixture(scope="session")
def write_sim():
    """Factory: write_sim(root, n_train, n_test, size=(96, 72), seed=0) -> root."""
    return write_sim_folder
