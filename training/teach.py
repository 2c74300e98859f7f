"""`hairbot teach`: the segmenter taught the person it serves, from a few frames whose hair masks a
caregiver corrected (issue 24; the page's Teach mode will write the same folders).

    hairbot teach FOLDER --out NEW.pt [--weights BASE.pt] [--hold-out NAME] [--epochs 30]
                  [--per-epoch 64] [--minutes 10] [--lr 0.0003] [--batch-size 8] [--seed 0] [--progress]

FOLDER holds one sub-folder per taught frame, each with rgb.png and mask.png (255 = hair; the
layout of `hairbot sim render` and of a `hairbot sim dataset` frame). One frame (`--hold-out`, by
default the last by name) is kept out of training: the held-out IoU through the segmenter, of the
base weights and of every epoch's, is what picks the result and what it prints. Training starts
from the base weights (default: the shipped ones, or the profile's) at their input size and box
margin, with the usual augmentation (each epoch sees `--per-epoch` augmented views of the taught
frames), and stops after `--epochs`, or before an epoch that would end past `--minutes`. `--progress`
prints one JSON line per epoch on standard output (`{"epoch", "epochs", "iou", "seconds"}`) and a
last one with the result (`{"done", "iou_before", "iou_after", "out"}`), for the page. NEW.pt is written only when training ends (written aside, then renamed), never over
BASE.pt: a crash or a kill leaves the weights in use as they were.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

from training.datasets import TEST, TRAIN, FileDataset, SampleFiles


def teach_folder(root: Path, hold_out: str | None = None) -> FileDataset:
    """The taught frames of `root` (sub-folders with rgb.png and mask.png), one held out ("test")."""
    frames = sorted(d for d in root.iterdir() if (d / "rgb.png").is_file() and (d / "mask.png").is_file()) \
        if root.is_dir() else []
    if len(frames) < 2:
        raise ValueError(f"{root}: need at least 2 taught frames (sub-folders with rgb.png and mask.png), "
                         f"found {len(frames)}")
    held = hold_out or frames[-1].name
    if held not in {d.name for d in frames}:
        raise ValueError(f"{root}: no taught frame named {held!r} to hold out")
    return FileDataset([SampleFiles(rgb=d / "rgb.png", mask=d / "mask.png",
                                    meta={"source": "taught", "split": TEST if d.name == held else TRAIN, "frame": d.name})
                        for d in frames])


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("teach", help="teach the segmenter a person from a few corrected frames",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("folder", type=Path, help="one sub-folder per taught frame: rgb.png, mask.png")
    p.add_argument("--out", type=Path, required=True, help="the new weights file (never the base's)")
    p.add_argument("--weights", type=Path, help="the weights to start from (default: the shipped ones)")
    p.add_argument("--hold-out", help="the taught frame kept out of training (default: the last by name)")
    p.add_argument("--epochs", type=int, default=30)
    p.add_argument("--per-epoch", type=int, default=64, help="augmented views of the taught frames per epoch")
    p.add_argument("--progress", action="store_true", help="JSON lines of progress on standard output")
    p.add_argument("--minutes", type=float, default=10.0, help="stop before an epoch that would end past this (the first always runs)")
    p.add_argument("--lr", type=float, default=3e-4)
    p.add_argument("--batch-size", type=int, default=8)
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import torch

    from services.segmenter.model import DEFAULT_WEIGHTS_PATH, WeightsNotFoundError, read_weights
    from services.segmenter.segment import Segmenter
    from training.evaluation import pipeline_iou
    from training.segmenter_training import TrainConfig, best_pipeline_iou, train

    base = args.weights or DEFAULT_WEIGHTS_PATH
    try:
        data = teach_folder(args.folder, args.hold_out)
        if args.out.resolve() == Path(base).resolve():
            raise ValueError("--out must not be the weights it starts from: they stay as they are")
        config = read_weights(Path(base))["config"]
        train_config = TrainConfig(input_width=config["input_width"], input_height=config["input_height"],
                                   epochs=args.epochs, batch_size=args.batch_size, learning_rate=args.lr,
                                   dice_weight=0.5, seed=args.seed, roi_margin=config.get("roi_margin", 0.0),
                                   decoder_channels=tuple(config["decoder_channels"]))
    except (OSError, ValueError, KeyError, WeightsNotFoundError) as error:
        print(f"hairbot teach: error: {error}", file=sys.stderr)
        return 2
    taught, held = data.split(TRAIN), data.split(TEST)
    views = FileDataset(taught.files * max(1, math.ceil(args.per_epoch / len(taught))))
    before = pipeline_iou(Segmenter.from_weights(Path(base)), held)

    began = time.monotonic()

    def progress(report) -> None:  # the page's bar: whichever of the epochs and the minutes ends first
        print(json.dumps({"epoch": report.epoch, "epochs": args.epochs, "iou": report.pipeline_iou,
                          "seconds": round(time.monotonic() - began, 1), "minutes": args.minutes}), flush=True)

    with tempfile.TemporaryDirectory(prefix="hairbot-teach-") as run_dir:
        history = train(views, held, train_config, Path(run_dir), init_weights=Path(base),
                        max_seconds=args.minutes * 60.0, log=lambda line: print(line, file=sys.stderr),
                        progress_stream=None if args.progress else sys.stderr, on_epoch=progress if args.progress else None)
        after = best_pipeline_iou(history)
        args.out.parent.mkdir(parents=True, exist_ok=True)
        partial = args.out.with_name(args.out.name + ".partial")
        torch.save(read_weights(Path(run_dir) / "best.pt"), partial)  # the weights alone, not the optimizer's state
        partial.replace(args.out)
    if args.progress:
        print(json.dumps({"done": True, "iou_before": before, "iou_after": after, "out": str(args.out)}), flush=True)
    print(f"taught {len(taught)} frames in {len(history)} epochs ({sum(r.seconds for r in history) / 60:.1f} min); "
          f"held-out frame {held.meta(0)['frame']}: IoU {before:.3f} with {base}, {after:.3f} with {args.out}")
    return 0
