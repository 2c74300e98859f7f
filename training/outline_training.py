"""`hairbot train-outline`: train the outline refiner (outline_refiner.py) on a segmenter's own
output, with its network frozen.

Each training image goes once through the segmenter as at inference (the box from a coarse pass,
the network, the guided upsampling); batches are patches of `patch_px` around the true outline
(four in five) or anywhere in the box, flipped at random, scored by binary cross-entropy on the
refined logits. Every `eval_every` steps the segmenter, refiner on, is scored on the held-out
split (IoU of its probability > 0.5, `hairbot eval-segmenter`'s "raw"); the best is saved with the
network in one weights file, which the segmenter then loads as usual. No resume: a run is minutes.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

import cv2
import numpy as np
import torch
import torch.nn.functional as F

from services.segmenter.guided_upsampling import guided_upsample
from services.segmenter.model import load_weights, save_weights
from services.segmenter.outline_refiner import DEFAULT_DILATIONS, OutlineRefiner
from services.segmenter.segment import Segmenter
from training.datasets import SampleSource
from training.evaluation import pipeline_iou
from training.progress import ProgressBar

OUTLINE_SHARE = 0.8  # of the patches centred on the true outline; the rest anywhere in the box


@dataclass(frozen=True, kw_only=True)
class OutlineTrainConfig:
    steps: int = 3000
    batch_size: int = 32  # patches per step
    patch_px: int = 96
    learning_rate: float = 3e-3
    channels: int = 8
    dilations: tuple[int, ...] = DEFAULT_DILATIONS
    eval_every: int = 250
    seed: int = 0

    def __post_init__(self) -> None:
        if min(self.steps, self.batch_size, self.patch_px, self.channels, self.eval_every) < 1 or self.learning_rate <= 0:
            raise ValueError("steps, batch_size, patch_px, channels and eval_every must be >= 1, learning_rate > 0")


@dataclass(frozen=True)
class BoxSample:
    """One training image as the refiner sees it, cut to the box the network looked at: colour
    uint8 (H, W, 3), true hair bool (H, W), the guided and the bilinear probability, float16, and
    the true outline's pixels (K, 2) rows and columns."""

    crop: np.ndarray
    truth: np.ndarray
    guided: np.ndarray
    bilinear: np.ndarray
    outline: np.ndarray


def box_sample(segmenter: Segmenter, rgb: np.ndarray, truth: np.ndarray) -> BoxSample:
    """What the segmenter (its refiner off, guided upsampling on) makes of one image."""
    box, seen, small = segmenter.network_view(rgb)
    crop, truth = rgb[box.slices], truth[box.slices]
    guided = guided_upsample(small, seen, crop, segmenter.upsampling)
    bilinear = cv2.resize(small, (box.width, box.height), interpolation=cv2.INTER_LINEAR)
    outline = np.argwhere(cv2.morphologyEx(truth.astype(np.uint8), cv2.MORPH_GRADIENT, np.ones((3, 3), np.uint8)) > 0)
    return BoxSample(crop.copy(), truth.copy(), guided.astype(np.float16), bilinear.astype(np.float16), outline)


def _patch(sample: BoxSample, size: int, rng: np.random.Generator) -> tuple[torch.Tensor, ...] | None:
    height, width = sample.truth.shape
    if height < size or width < size:
        return None
    if len(sample.outline) and rng.random() < OUTLINE_SHARE:
        cy, cx = sample.outline[rng.integers(len(sample.outline))]
    else:
        cy, cx = rng.integers(height), rng.integers(width)
    y0, x0 = int(np.clip(cy - size // 2, 0, height - size)), int(np.clip(cx - size // 2, 0, width - size))
    rows, cols = slice(y0, y0 + size), slice(x0, x0 + size)
    rgb = torch.from_numpy(np.ascontiguousarray(sample.crop[rows, cols])).permute(2, 0, 1)[None].float().div_(255.0)
    parts = [rgb] + [torch.from_numpy(a[rows, cols].astype(np.float32))[None, None]
                     for a in (sample.guided, sample.bilinear, sample.truth)]
    if rng.random() < 0.5:
        parts = [p.flip(-1) for p in parts]
    return tuple(parts)


def train_outline(
    weights: Path, train_set: SampleSource, val_set: SampleSource, config: OutlineTrainConfig, out: Path,
    *, log: Callable[[str], None] = print, progress_stream: TextIO | None = sys.stderr,
) -> list[tuple[int, float, float]]:
    """Train a refiner for the network in `weights`; write the network with the best refiner to
    `out`. Returns (step, mean loss since the last evaluation, held-out IoU) per evaluation, the
    first at step 0 (the network and its guided upsampling alone)."""
    if len(train_set) == 0 or len(val_set) == 0:
        raise ValueError(f"need training and held-out samples, got {len(train_set)} and {len(val_set)}")
    device = torch.device("cpu")
    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    network = load_weights(weights, device)
    segmenter = Segmenter(network, input_size=(network.config.input_width, network.config.input_height), device=device)
    bar = ProgressBar("outline: images", len(train_set), progress_stream)
    samples = []
    for i in range(len(train_set)):
        sample = train_set[i]
        samples.append(box_sample(segmenter, sample.rgb, sample.mask))
        bar.step("", images=1)
    bar.close()
    refiner = OutlineRefiner(config.channels, config.dilations)
    optimizer = torch.optim.AdamW(refiner.parameters(), lr=config.learning_rate, weight_decay=1e-4)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, T_max=config.steps)
    history = [(0, float("nan"), pipeline_iou(segmenter, val_set))]
    log(f"step 0: held-out IoU {history[0][2]:.4f} (guided upsampling alone)")
    best, losses = history[0][2], []
    bar = ProgressBar("outline: steps", config.steps, progress_stream, unit="patch")
    for step in range(1, config.steps + 1):
        patches = []
        while len(patches) < config.batch_size:
            patch = _patch(samples[rng.integers(len(samples))], config.patch_px, rng)
            if patch is not None:
                patches.append(patch)
        rgb, guided, bilinear, truth = (torch.cat(p) for p in zip(*patches, strict=True))
        refiner.train()
        loss = F.binary_cross_entropy_with_logits(refiner(rgb, guided, bilinear), truth)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        schedule.step()
        losses.append(loss.item())
        bar.step(f"loss {np.mean(losses):.4f}", images=config.batch_size)
        if step % config.eval_every == 0 or step == config.steps:
            segmenter.outline = refiner.eval()
            iou = pipeline_iou(segmenter, val_set)
            history.append((step, float(np.mean(losses)), iou))
            losses = []
            if iou > best:
                best = iou
                save_weights(network, out, refiner)
            log(f"step {step}: loss {history[-1][1]:.4f}, held-out IoU {iou:.4f}{' (best)' if iou == best else ''}")
    bar.close()
    if not out.is_file():
        log(f"no refiner beat the guided upsampling alone ({history[0][2]:.4f}): {out} not written")
    return history
