"""Training loop for the hair segmentation network: binary cross-entropy (the paper's loss),
optionally plus Dice, the Lovász hinge and a loss after the guided upsampling; AdamW with a cosine
learning rate, IoU and F1 on the held-out split after every epoch, checkpoints that resume
exactly, and a seed that fixes the run.

The best epoch is the one whose whole per-frame pipeline scores best on the held-out split (the box
from a coarse pass, the network, the guided upsampling: `hairbot eval-segmenter`'s raw IoU), not
the network at its own resolution: fine-tuning the shipped weights on 2240 frames, the network's
IoU picked epoch 3 (val 0.940 through the pipeline) where epoch 10 scored 0.943.

Files in `out_dir`: `last.pt` (model, optimiser, schedule, epoch, history: what --resume reads),
`best.pt` (weights of the epoch with the best held-out IoU: what `hairbot segment --weights` and
the segmenter service load) and `history.json` (per-epoch loss and scores, readable).

Reproducibility: augmentation draws from a generator seeded by (seed, epoch, sample index) and the
shuffle order by (seed, epoch), so a resumed run sees the same data as an uninterrupted one.
"""

from __future__ import annotations

import copy
import json
import math
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TextIO

import cv2
import numpy as np
import torch
import torch.nn.functional as F
from torch.utils.data import DataLoader

from services.segmenter.guided_upsampling import GuidedUpsampling, guided_upsample_tensor
from services.segmenter.hair_roi import box_around
from services.segmenter.model import (
    CHECKPOINT_FORMAT,
    DEFAULT_INPUT_SIZE,
    HairSegNet,
    ModelConfig,
    default_device,
    load_weights,
    save_weights,
    weights_payload,
)
from services.segmenter.segment import Segmenter
from services.segmenter.squeezenet import load_imagenet_weights
from training.augmentation import AugmentationConfig, augment, fit_to_input
from training.datasets import SampleSource
from training.decoder_widening import can_widen, widened_state
from training.evaluation import pipeline_iou
from training.lovasz_hinge import lovasz_hinge
from training.metrics import grouped_scores, mask_score, mean_score
from training.progress import ProgressBar
from training.realism import RealismConfig, finish, realistic


@dataclass(frozen=True, kw_only=True)
class TrainConfig:
    """Everything that shapes the result (saved in checkpoints; a resumed run must match).
    Input size in pixels; learning_rate: AdamW's, decayed to 0 by a cosine over all steps;
    dice_weight: loss = BCE + dice_weight x (1 - soft Dice), 0 = the paper's BCE alone;
    lovasz_weight: plus this x the Lovász hinge (lovasz_hinge.py), a surrogate of 1 - IoU per image.
    roi_margin: > 0, most samples show a box around the true hair with about this margin, as the
    segmenter crops at inference (hair_roi.py); 0, whole images only.
    guided_weight: plus this x the squared error, at GUIDED_DETAIL x the input's resolution, of the
    probability brought there by the guided upsampling (guided_upsampling.py), as the segmenter
    does: the network then learns what scores after it, where most of its error lies."""

    input_width: int = DEFAULT_INPUT_SIZE[0]
    input_height: int = DEFAULT_INPUT_SIZE[1]
    epochs: int = 30
    batch_size: int = 16
    learning_rate: float = 1e-3
    weight_decay: float = 1e-4
    dice_weight: float = 0.0
    lovasz_weight: float = 0.0
    guided_weight: float = 0.0
    seed: int = 0
    augment: bool = True
    roi_margin: float = 0.25
    full_res_channels: int = 0
    realism: float = 0.0  # vary simulated samples' rooms, clothes and skin, add hard negatives (realism.py): x its chances
    decoder_channels: tuple[int, int, int, int] = ModelConfig.decoder_channels  # at 1/16, 1/8, 1/4, 1/2

    def __post_init__(self) -> None:
        object.__setattr__(self, "decoder_channels", tuple(int(c) for c in self.decoder_channels))
        if len(self.decoder_channels) != 4 or min(self.decoder_channels) < 1:
            raise ValueError(f"decoder_channels needs 4 counts >= 1 (at 1/16, 1/8, 1/4, 1/2), got {self.decoder_channels}")
        if self.epochs < 1 or self.batch_size < 1 or self.learning_rate <= 0.0:
            raise ValueError("epochs and batch_size must be >= 1 and learning_rate > 0")
        if min(self.dice_weight, self.lovasz_weight, self.guided_weight) < 0.0:
            raise ValueError(f"loss weights must be >= 0, got dice {self.dice_weight}, lovasz {self.lovasz_weight}, "
                             f"guided {self.guided_weight}")
        if self.roi_margin < 0.0:
            raise ValueError(f"roi_margin must be >= 0, got {self.roi_margin}")


# With boxes on, this share of training samples still shows the whole image: the segmenter's
# coarse pass, which finds the first box, runs the same network on whole frames.
WHOLE_IMAGE_SHARE = 0.25
# Training boxes take a margin of the configured one times a factor from this range, so the
# network also copes with a box from a mask that was too small or too large.
MARGIN_JITTER = (0.5, 1.8)
# The guided loss's resolution, x the network's input: the held-out boxes (margin 0.15) are a
# median 2.1x the input's width.
GUIDED_DETAIL = 2


class NetworkSamples(torch.utils.data.Dataset):
    """Samples as network tensors: image float32 (3, h, w) in [0, 1], mask float32 (1, h, w); with
    detail > 1 also the same view at detail x (h, w), image and mask, of which the image is the
    area-average (as the segmenter shrinks a box)."""

    def __init__(self, samples: SampleSource, size: tuple[int, int], augmentation: AugmentationConfig | None,
                 seed: int, roi_margin: float = 0.0, detail: int = 1, realism: RealismConfig | None = None) -> None:
        self.samples, self.size, self.augmentation, self.seed = samples, size, augmentation, seed
        self.roi_margin, self.detail, self.realism = roi_margin, detail, realism
        self.epoch = 0

    def __len__(self) -> int:
        return len(self.samples)

    def __getitem__(self, index: int) -> tuple[torch.Tensor, ...]:
        sample = self.samples[index]
        fine = (self.size[0] * self.detail, self.size[1] * self.detail)
        if self.augmentation is None:
            box = box_around(sample.mask, self.size, self.roi_margin) if self.roi_margin > 0.0 else None
            rgb, mask = fit_to_input(sample.rgb, sample.mask, fine, box)
        else:
            rng = np.random.default_rng((self.seed, self.epoch, index))
            rgb, mask = sample.rgb, sample.mask
            if self.realism is not None:
                rgb, mask = realistic(rgb, mask, sample.parts, rng, self.realism)
            box = None
            if self.roi_margin > 0.0 and rng.random() >= WHOLE_IMAGE_SHARE:
                box = box_around(mask, self.size, self.roi_margin * rng.uniform(*MARGIN_JITTER))
            rgb, mask = augment(rgb, mask, self.size, rng, self.augmentation, box, self.detail)
            if self.realism is not None:
                rgb = finish(rgb, rng, self.realism)
        if self.detail == 1:
            return _tensor(rgb), _tensor(mask)
        small_rgb = cv2.resize(rgb, self.size, interpolation=cv2.INTER_AREA)
        small_mask = cv2.resize(mask.astype(np.uint8), self.size, interpolation=cv2.INTER_NEAREST)
        return _tensor(small_rgb), _tensor(small_mask), _tensor(rgb), _tensor(mask)


def _tensor(image: np.ndarray) -> torch.Tensor:
    """uint8 (h, w, 3) colour -> float (3, h, w) in [0, 1]; a bool or 0/1 mask (h, w) -> float (1, h, w)."""
    if image.ndim == 3:
        return torch.from_numpy(image).permute(2, 0, 1).float().div_(255.0)
    return torch.from_numpy(image.astype(np.float32))[None]


def guided_loss(logits: torch.Tensor, images: torch.Tensor, fine_images: torch.Tensor,
                fine_masks: torch.Tensor) -> torch.Tensor:
    """Mean squared error of the network's probability after the segmenter's guided upsampling
    (its default settings) at the finer resolution. Squared rather than cross-entropy: the guided
    output is an affine fit that can leave [0, 1], and a clip there would stop its gradient."""
    upsampled = guided_upsample_tensor(torch.sigmoid(logits), images, fine_images, GuidedUpsampling())
    return F.mse_loss(upsampled, fine_masks)


def segmentation_loss(logits: torch.Tensor, target: torch.Tensor, dice_weight: float,
                      lovasz_weight: float = 0.0) -> torch.Tensor:
    """Binary cross-entropy on logits, plus dice_weight x (1 - soft Dice) and lovasz_weight x the
    Lovász hinge, both averaged per image."""
    loss = F.binary_cross_entropy_with_logits(logits, target)
    if lovasz_weight > 0.0:
        loss = loss + lovasz_weight * lovasz_hinge(logits, target)
    if dice_weight > 0.0:
        p = torch.sigmoid(logits).flatten(1)
        t = target.flatten(1)
        dice = (2.0 * (p * t).sum(1) + 1.0) / (p.sum(1) + t.sum(1) + 1.0)  # +1: empty masks score 1
        loss = loss + dice_weight * (1.0 - dice).mean()
    return loss


@dataclass(frozen=True)
class EpochReport:
    epoch: int  # 1-based
    train_loss: float
    val_iou: float
    val_f1: float
    val_by_style: dict[str, tuple[float, float, int]]  # style -> (IoU, F1, images)
    seconds: float
    pipeline_iou: float = float("nan")  # the held-out IoU through the segmenter (NaN: runs from before it)


@torch.no_grad()
def evaluate(model: HairSegNet, samples: NetworkSamples, metas: Sequence[Mapping[str, str]], device: torch.device,
             batch_size: int) -> tuple[float, float, dict[str, tuple[float, float, int]]]:
    """Mean held-out IoU and F1 at the network's resolution (threshold 0.5), and per style. With
    boxes on, each image's box comes from its true mask: this scores the network, not the box
    finding (`hairbot eval-segmenter` scores the whole pipeline)."""
    model.eval()
    scores = []
    for images, masks in DataLoader(samples, batch_size=batch_size):
        predicted = model(images.to(device)) > 0.0  # logit 0 = probability 0.5
        for p, t in zip(predicted.cpu().numpy()[:, 0], masks.numpy()[:, 0] > 0.5, strict=True):
            scores.append(mask_score(p, t))
    overall = mean_score(scores)
    by_style = {k: (v.iou, v.f1, v.count) for k, v in grouped_scores(scores, metas, "style").items()}
    return overall.iou, overall.f1, by_style


def train(
    train_set: SampleSource,
    val_set: SampleSource,
    config: TrainConfig,
    out_dir: Path,
    *,
    resume: Path | None = None,
    imagenet_weights: Path | None = None,
    init_weights: Path | None = None,
    device: torch.device | None = None,
    workers: int = 0,
    log: Callable[[str], None] = print,
    progress_stream: TextIO | None = sys.stderr,
    max_seconds: float | None = None,
    on_epoch: Callable[[EpochReport], None] | None = None,
) -> list[EpochReport]:
    """Train (or resume from a last.pt) and return the history of every epoch so far.
    init_weights: a trained segmenter (weights file or checkpoint) to fine-tune, e.g. the shipped
    model on Figaro1k, at any input size; a wider decoder grows from its decoder, a narrower one
    takes only its encoder (`_load_trained_weights`).
    workers: data-loading processes (the result does not depend on them).
    max_seconds: stop before an epoch that would end past this many seconds from the start, judged
    by the last epoch's length (None: all epochs).
    on_epoch: called with each epoch's report once its checkpoint is saved."""
    if len(train_set) == 0 or len(val_set) == 0:
        raise ValueError(f"need training and held-out samples, got {len(train_set)} and {len(val_set)}")
    device = device or default_device()
    torch.manual_seed(config.seed)
    size = (config.input_width, config.input_height)
    model = HairSegNet(ModelConfig(input_width=config.input_width, input_height=config.input_height,
                                   roi_margin=config.roi_margin, full_res_channels=config.full_res_channels,
                                   decoder_channels=config.decoder_channels))
    if imagenet_weights is not None and resume is None:
        load_imagenet_weights(model.encoder, imagenet_weights)
    if init_weights is not None and resume is None:
        _load_trained_weights(model, init_weights)
    model.to(device)
    optimizer = torch.optim.AdamW(model.parameters(), lr=config.learning_rate, weight_decay=config.weight_decay)
    steps_per_epoch = -(-len(train_set) // config.batch_size)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, T_max=config.epochs * steps_per_epoch)
    history: list[EpochReport] = []
    if resume is not None:
        state = _load_checkpoint(resume)
        if TrainConfig(**state["train_config"]) != config:
            raise ValueError(f"{resume} was trained with {state['train_config']}, not {asdict(config)}")
        model.load_state_dict(state["weights"]["state_dict"])
        optimizer.load_state_dict(state["optimizer"])
        schedule.load_state_dict(state["schedule"])
        history = [EpochReport(**report) for report in state["history"]]
        log(f"resumed from {resume} after epoch {len(history)}")
    augmentation = AugmentationConfig() if config.augment else None
    detail = GUIDED_DETAIL if config.guided_weight > 0.0 else 1
    realism = RealismConfig().scaled(config.realism) if config.realism > 0 and augmentation is not None else None
    if realism is not None and hasattr(train_set, "with_parts"):
        train_set = train_set.with_parts()
    train_samples = NetworkSamples(train_set, size, augmentation, config.seed, config.roi_margin, detail, realism)
    val_samples = NetworkSamples(val_set, size, None, config.seed, config.roi_margin)
    val_metas = [val_set.meta(i) for i in range(len(val_set))]
    out_dir.mkdir(parents=True, exist_ok=True)
    began = time.perf_counter()
    for epoch in range(len(history) + 1, config.epochs + 1):
        last_took = history[-1].seconds if history else 0.0
        if max_seconds is not None and time.perf_counter() - began + last_took > max_seconds:
            log(f"stopped after epoch {epoch - 1}: another would end past the {max_seconds / 60:.2g} min allowed")
            break
        started = time.perf_counter()
        train_samples.epoch = epoch
        shuffle = torch.Generator().manual_seed(config.seed * 100_003 + epoch)
        loader = DataLoader(train_samples, batch_size=config.batch_size, shuffle=True, generator=shuffle,
                            num_workers=workers, drop_last=False)
        bar = ProgressBar(f"epoch {epoch}/{config.epochs}", steps_per_epoch, progress_stream)
        loss = _train_epoch(model, loader, optimizer, schedule, config, device, bar)
        iou, f1, by_style = evaluate(model, val_samples, val_metas, device, config.batch_size)
        score = pipeline_iou(Segmenter(copy.deepcopy(model), input_size=size, device=device), val_set)
        report = EpochReport(epoch, loss, iou, f1, by_style, time.perf_counter() - started, score)
        is_best = score > best_pipeline_iou(history)
        history.append(report)
        _save(model, optimizer, schedule, config, history, out_dir, is_best)
        log(f"epoch {epoch}/{config.epochs}: loss {report.train_loss:.4f}, held-out IoU {score:.4f} through the "
            f"segmenter{' (best)' if is_best else ''}, {iou:.4f} (F1 {f1:.4f}) at the network's resolution, "
            f"{report.seconds:.1f} s")
        if on_epoch is not None:
            on_epoch(report)
    return history


def best_pipeline_iou(history: Sequence[EpochReport]) -> float:
    """The best held-out IoU through the segmenter so far; -inf before the first (or for runs from
    before it was measured, whose next epoch then becomes the best)."""
    return max((r.pipeline_iou for r in history if math.isfinite(r.pipeline_iou)), default=-math.inf)


def _train_epoch(model: HairSegNet, loader: DataLoader, optimizer: torch.optim.Optimizer,
                 schedule: torch.optim.lr_scheduler.LRScheduler, config: TrainConfig, device: torch.device,
                 bar: ProgressBar) -> float:
    """One pass over the training data; returns the mean loss per image."""
    model.train()
    total, seen = 0.0, 0
    for batch in loader:
        images, masks, *fine = (t.to(device) for t in batch)
        logits = model(images)
        loss = segmentation_loss(logits, masks, config.dice_weight, config.lovasz_weight)
        if fine:
            loss = loss + config.guided_weight * guided_loss(logits, images, *fine)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        schedule.step()
        total += loss.item() * len(images)
        seen += len(images)
        bar.step(f"loss {total / seen:.4f}", images=len(images))
    bar.close()
    return total / seen


def _load_trained_weights(model: HairSegNet, path: Path) -> None:
    trained = load_weights(path, torch.device("cpu"))
    ours, theirs = model.config, trained.config
    # The network is fully convolutional: its weights fit any input size, so fine-tuning may change it.
    if theirs.decoder_channels == ours.decoder_channels:
        state = trained.state_dict()
    elif can_widen(theirs.decoder_channels, ours.decoder_channels):
        # A wider decoder: theirs grown into it, computing what theirs did (decoder_widening.py).
        state = widened_state(trained, model)
    else:
        # Narrower at some scale: their encoder, a decoder of our own from scratch.
        model.encoder.load_state_dict(trained.encoder.state_dict())
        return
    if theirs.full_res_channels != ours.full_res_channels:
        if theirs.full_res_channels:
            raise ValueError(f"{path} has a full-resolution step of {theirs.full_res_channels} channels; "
                             f"train with --full-res-channels {theirs.full_res_channels} to fine-tune it")
        # Adding the step to trained weights: it starts at zero (HairSegNet), the rest is theirs.
        state.update({k: v for k, v in model.state_dict().items() if k.startswith(("up1.", "head1."))})
    model.load_state_dict(state)


def _load_checkpoint(path: Path) -> dict:
    state = torch.load(path, map_location="cpu", weights_only=True)
    if not isinstance(state, dict) or state.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"{path} is not a training checkpoint (a last.pt written by train-segmenter)")
    state["train_config"].setdefault("roi_margin", 0.0)  # runs from before boxes saw whole images
    state["train_config"].setdefault("full_res_channels", 0)
    state["train_config"].setdefault("lovasz_weight", 0.0)
    state["train_config"].setdefault("guided_weight", 0.0)
    state["train_config"].setdefault("decoder_channels", ModelConfig.decoder_channels)
    return state


def checkpoint_config(path: Path) -> TrainConfig:
    """The configuration a checkpoint was trained with: a resumed run continues with it."""
    return TrainConfig(**_load_checkpoint(path)["train_config"])


def _save(model: HairSegNet, optimizer: torch.optim.Optimizer, schedule: torch.optim.lr_scheduler.LRScheduler,
          config: TrainConfig, history: list[EpochReport], out_dir: Path, is_best: bool) -> None:
    state = {
        "format": CHECKPOINT_FORMAT, "weights": weights_payload(model), "optimizer": optimizer.state_dict(),
        "schedule": schedule.state_dict(), "train_config": asdict(config), "history": [asdict(r) for r in history],
    }
    # Write then rename, so an interrupted save never leaves a corrupt last.pt to resume from.
    partial = out_dir / "last.pt.partial"
    torch.save(state, partial)
    partial.replace(out_dir / "last.pt")
    if is_best:
        save_weights(model, out_dir / "best.pt")
    (out_dir / "history.json").write_text(json.dumps([asdict(r) for r in history], indent=1))
