"""`hairbot segment` (one image, offline), `hairbot train-segmenter` and `hairbot train-outline`.

    hairbot segment RGB.png [--depth DEPTH.png --camera CAMERA.json] --out MASK.png [--weights W.pt]
    hairbot train-segmenter --sim-dir DIR [--figaro DIR] [--celebamask DIR] --out RUN_DIR
    hairbot train-outline --weights W.pt --sim-dir DIR [...] --out W_OUTLINE.pt

CAMERA.json: {"K": [[fx, 0, cx], [0, fy, cy], [0, 0, 1]], "depth_scale": 0.001} (metres per depth
unit). DEPTH.png: uint16, registered to RGB.png, 0 = no depth. MASK.png: 0 / 255, the size of
RGB.png. `segment` prints a JSON summary (hair pixels, hair plane in the camera frame, timings).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2
import numpy as np
import torch

from services.segmenter.model import DEFAULT_INPUT_SIZE, DEFAULT_WEIGHTS_PATH, WeightsNotFoundError
from services.segmenter.segment import Segmenter
from training.datasets import TEST, TRAIN, celebamask_hq, figaro1k, read_rgb, sim_folder
from training.outline_training import OutlineTrainConfig, train_outline
from training.segmenter_training import TrainConfig, best_pipeline_iou, checkpoint_config, train


def _integers(example: str, count: int | None = None):
    """An argparse type: comma-separated integers like `example` (exactly `count` of them, if given)."""
    def parse(text: str) -> tuple[int, ...]:
        try:
            values = tuple(int(v) for v in text.split(","))
        except ValueError:
            values = ()
        if not values or (count is not None and len(values) != count):
            raise argparse.ArgumentTypeError(f"expected {f'{count} ' if count else ''}comma-separated integers like {example}, got {text!r}")
        return values
    return parse


def _size(text: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT such as 192x144, got {text!r}") from None
    return width, height


def register(subparsers: argparse._SubParsersAction) -> None:
    segment = subparsers.add_parser("segment", help="segment the hair in one image (no temporal smoothing)")
    segment.add_argument("rgb", type=Path, metavar="RGB.png")
    segment.add_argument("--depth", type=Path, metavar="DEPTH.png", help="uint16 depth registered to RGB")
    segment.add_argument("--camera", type=Path, metavar="CAMERA.json", help='{"K": 3x3, "depth_scale": 0.001}')
    segment.add_argument("--out", type=Path, required=True, metavar="MASK.png")
    segment.add_argument("--weights", type=Path, help="weights file (default: the shipped weights)")
    segment.add_argument("--device", help="cpu or cuda (default: cuda when present)")
    segment.add_argument("--outline", action="store_true", help="with the weights' outline refiner (more exact, slower)")
    segment.set_defaults(func=run_segment)

    train = subparsers.add_parser("train-segmenter", help="train the hair segmentation network")
    _data_arguments(train)
    train.add_argument("--out", type=Path, required=True, metavar="RUN_DIR", help="checkpoints: last.pt, best.pt")
    train.add_argument("--resume", type=Path, metavar="RUN_DIR/last.pt", help="continue with its settings")
    train.add_argument("--imagenet-weights", type=Path, metavar="squeezenet1_1-b8a52dc0.pth",
                       help="torchvision SqueezeNet 1.1 ImageNet state_dict to start the encoder from")
    train.add_argument("--init-weights", type=Path, metavar="hair_segmenter.pt",
                       help="fine-tune a trained segmenter (the shipped weights, a best.pt) instead of "
                            "starting fresh")
    train.add_argument("--input-size", type=_size, default=DEFAULT_INPUT_SIZE, metavar="WxH",
                       help="network input, 4:3 like the camera (default %dx%d)" % DEFAULT_INPUT_SIZE)
    train.add_argument("--epochs", type=int, default=30)
    train.add_argument("--batch-size", type=int, default=16)
    train.add_argument("--lr", type=float, default=1e-3)
    train.add_argument("--weight-decay", type=float, default=1e-4)
    train.add_argument("--dice-weight", type=float, default=0.0, help="loss = BCE + this x (1 - Dice)")
    train.add_argument("--lovasz-weight", type=float, default=0.0,
                       help="plus this x the Lovász hinge, a surrogate of 1 - IoU per image (lovasz_hinge.py)")
    train.add_argument("--guided-weight", type=float, default=0.0,
                       help="plus this x the squared error after the guided upsampling, at twice the input's "
                            "resolution (what the segmenter scores; 0: off)")
    train.add_argument("--roi-margin", type=float, default=TrainConfig.roi_margin,
                       help="train on boxes around the hair with this margin, as the segmenter crops (0: whole images)")
    train.add_argument("--full-res-channels", type=int, default=0, metavar="C",
                       help="a learned last step to the input's resolution with C channels (0: bilinear; "
                            "added at zero to --init-weights that lack it)")
    train.add_argument("--decoder-channels", type=_integers("128,64,32,16", 4), default=TrainConfig.decoder_channels, metavar="C16,C8,C4,C2",
                       help="the decoder's widths at 1/16, 1/8, 1/4, 1/2 (default %(default)s); with --init-weights of "
                            "narrower widths, theirs grows into it unchanged; otherwise only their encoder is taken")
    train.add_argument("--no-augment", action="store_true")
    train.add_argument("--realism", type=float, nargs="?", const=1.0, default=0.0, metavar="SHARE",
                       help="vary the simulated samples' rooms, clothes and skin with real people-free photographs "
                            "and textures, add hard negatives, greyscale and JPEG (training/realism.py; needs "
                            "scikit-image); SHARE scales every chance (default 1 when given)")
    train.add_argument("--seed", type=int, default=0)
    train.add_argument("--workers", type=int, default=0, help="data loading processes")
    train.add_argument("--device", help="cpu or cuda (default: cuda when present)")
    train.set_defaults(func=run_train)

    outline = subparsers.add_parser("train-outline", help="train the outline refiner of a trained segmenter (its network frozen)")
    _data_arguments(outline)
    outline.add_argument("--weights", type=Path, default=DEFAULT_WEIGHTS_PATH, help="the segmenter (default: the shipped one)")
    outline.add_argument("--out", type=Path, required=True, metavar="W_OUTLINE.pt", help="its network with the best refiner")
    defaults = OutlineTrainConfig()
    outline.add_argument("--steps", type=int, default=defaults.steps)
    outline.add_argument("--batch-size", type=int, default=defaults.batch_size, help="patches per step")
    outline.add_argument("--patch-px", type=int, default=defaults.patch_px)
    outline.add_argument("--lr", type=float, default=defaults.learning_rate)
    outline.add_argument("--channels", type=int, default=defaults.channels)
    outline.add_argument("--dilations", type=_integers("1,2,1"), default=defaults.dilations, metavar="D1,D2,...",
                         help="one per 3x3 convolution (default %s: a 9x9 view)" % ",".join(map(str, defaults.dilations)))
    outline.add_argument("--eval-every", type=int, default=defaults.eval_every, help="steps between held-out scores")
    outline.add_argument("--seed", type=int, default=defaults.seed)
    outline.set_defaults(func=run_train_outline)


def _data_arguments(parser: argparse.ArgumentParser) -> None:
    data = parser.add_argument_group("data (at least one; the train split trains, the held-out split scores)")
    data.add_argument("--sim-dir", type=Path, action="append", default=[], help="folder of `hairbot sim dataset`")
    data.add_argument("--figaro", type=Path, help="Figaro1k folder (holds Original/ and GT/)")
    data.add_argument("--celebamask", type=Path, help="CelebAMask-HQ folder (holds CelebA-HQ-img/)")
    data.add_argument("--held-out-split", default=TEST, help="split scored during training (default %(default)s)")


def _data(args: argparse.Namespace):
    """(train split, held-out split) of the chosen sources, or None after saying what is missing."""
    sources = [sim_folder(d) for d in args.sim_dir]
    sources += [figaro1k(args.figaro)] if args.figaro else []
    sources += [celebamask_hq(args.celebamask)] if args.celebamask else []
    if not sources:
        print("error: give at least one data source: --sim-dir, --figaro or --celebamask", file=sys.stderr)
        return None
    everything = sum(sources[1:], sources[0])
    train_set, val_set = everything.split(TRAIN), everything.split(args.held_out_split)
    print(f"{len(train_set)} training and {len(val_set)} held-out samples")
    if len(train_set) == 0 or len(val_set) == 0:
        print(f"error: need samples in split {TRAIN!r} and in the held-out split {args.held_out_split!r}",
              file=sys.stderr)
        return None
    return train_set, val_set


def run_train_outline(args: argparse.Namespace) -> int:
    data = _data(args)
    if data is None:
        return 2
    try:
        config = OutlineTrainConfig(steps=args.steps, batch_size=args.batch_size, patch_px=args.patch_px,
                                    learning_rate=args.lr, channels=args.channels, dilations=args.dilations,
                                    eval_every=args.eval_every,
                                    seed=args.seed)
        history = train_outline(args.weights, *data, config, args.out)
    except (ValueError, WeightsNotFoundError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    best = max(history, key=lambda h: h[2])
    print(f"best held-out IoU {best[2]:.4f} at step {best[0]} (guided upsampling alone {history[0][2]:.4f})"
          + (f": {args.out}" if best[0] else ""))
    return 0


def _load_camera(path: Path) -> tuple[np.ndarray, float]:
    camera = json.loads(path.read_text())
    K = np.asarray(camera["K"], dtype=np.float64)
    if K.shape != (3, 3):
        raise ValueError(f"{path}: K must be 3x3, got {K.shape}")
    return K, float(camera.get("depth_scale", 0.001))


def run_segment(args: argparse.Namespace) -> int:
    rgb = read_rgb(args.rgb)
    depth = None
    if args.depth is not None:
        depth = cv2.imread(str(args.depth), cv2.IMREAD_UNCHANGED)
        if depth is None or depth.dtype != np.uint16 or depth.ndim != 2:
            print(f"error: {args.depth} is not a single-channel uint16 depth image", file=sys.stderr)
            return 2
    K, depth_scale = _load_camera(args.camera) if args.camera else (None, 0.001)
    try:
        segmenter = Segmenter.from_weights(
            args.weights or DEFAULT_WEIGHTS_PATH, device=torch.device(args.device) if args.device else None,
            outline=args.outline,
        )
    except WeightsNotFoundError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    result = segmenter.segment_image(rgb, depth, K, depth_scale)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(args.out), result.mask.astype(np.uint8) * 255):
        print(f"error: cannot write {args.out}", file=sys.stderr)
        return 1
    plane = result.plane
    summary = {
        "mask": str(args.out),
        "hair_pixels": int(result.mask.sum()),
        "plane": None if plane is None else {
            "point_m": plane.point.round(4).tolist(), "normal": plane.normal.round(4).tolist(),
            "rms_m": round(plane.rms_m, 4), "points": plane.n_points,
        },
        "timing_ms": {k: round(v, 2) for k, v in vars(result.timing).items()},
    }
    print(json.dumps(summary))
    return 0


def run_train(args: argparse.Namespace) -> int:
    data = _data(args)
    if data is None:
        return 2
    train_set, val_set = data
    if args.resume:
        config = checkpoint_config(args.resume)
    else:
        config = TrainConfig(
            input_width=args.input_size[0], input_height=args.input_size[1], epochs=args.epochs,
            batch_size=args.batch_size, learning_rate=args.lr, weight_decay=args.weight_decay,
            dice_weight=args.dice_weight, lovasz_weight=args.lovasz_weight,
            guided_weight=args.guided_weight, seed=args.seed, augment=not args.no_augment, roi_margin=args.roi_margin,
            full_res_channels=args.full_res_channels, decoder_channels=args.decoder_channels, realism=args.realism,
        )
    device = torch.device(args.device) if args.device else None
    history = train(train_set, val_set, config, args.out, resume=args.resume,
                    imagenet_weights=args.imagenet_weights, init_weights=args.init_weights,
                    device=device, workers=args.workers)
    best = max(history, key=lambda r: best_pipeline_iou([r]))
    print(f"best held-out IoU {best.pipeline_iou:.4f} through the segmenter at epoch {best.epoch}: {args.out / 'best.pt'}")
    return 0
