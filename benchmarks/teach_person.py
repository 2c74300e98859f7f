"""Teaching the segmenter a person it was not trained on (issue 24), measured in the simulator.

    python -m benchmarks.teach_person --out DIR [--teach 5] [--eval 20] [--strokes 10] [--minutes 10] [--seconds 5]

The person: a thinning (density 0.6) blue-black medium cut, skin darker than the darkest tone datasets
draw, against a dark wall (none of the three is in the shipped training set: full heads of black
to grey hair, five skin tones and what lies between them). `--teach` frames of them (the head turned
a little between frames, one room light) are written with their true masks as the caregiver's
corrections, and taught with `hairbot teach` in its own process, as the page runs it; `--eval`
other frames (other head turns, views and lights) score the shipped weights and the taught ones
(the segmenter's mean IoU per frame, probability > 0.5, as `eval-segmenter`'s raw column), and
the whole frame pipeline (network, upsampling, refinement, plane, one thread) is timed with each.
Prints a table; `--json` one object.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from sim_world.appearance import Appearance
from sim_world.frame_io import write_frame
from sim_world.head import HeadParams
from sim_world.style import HairStyle
from sim_world.world import World

STYLE = HairStyle(length="medium", curl="straight", color="blue-black", parting="none", flow="down", teased=0.2, density=0.6)
SKIN = np.array([0.06, 0.035, 0.022])  # linear RGB; the darkest tone datasets draw is (0.09, 0.05, 0.03)
WALL = np.array([0.03, 0.028, 0.025])  # a dark wall or chair behind them
PERSON_SEED = 7301
VIEWS = ("left", "front", "right")


def person_world(rng: np.random.Generator, teaching: bool) -> World:
    """The person with the head turned at random; a fixed room light for the taught frames, a
    random mild one for the others."""
    head = HeadParams(yaw_rad=float(rng.normal(0, 0.12)), pitch_rad=float(rng.normal(0, 0.07)),
                      roll_rad=float(rng.normal(0, 0.04)), scale=1.03, width=0.98)
    world = World(STYLE, PERSON_SEED, head, randomize="mild", view_jitter=True)
    light = Appearance.sample(np.random.default_rng(1 if teaching else int(rng.integers(2**31))), "mild").light
    world.appearance = dataclasses.replace(world.appearance, light=light, skin_rgb=SKIN, background="wall",
                                           background_rgb=WALL, background_rgb2=WALL * 0.95)
    return world


def render_person(out: Path, count: int, teaching: bool, seed: int) -> list[Path]:
    rng = np.random.default_rng(seed)
    folders = []
    for i in range(count):
        world = person_world(rng, teaching)
        frame = world.render(VIEWS[i % len(VIEWS)], float(rng.uniform(0, 20)))
        folders.append(out / f"{i:02d}")
        write_frame(frame, folders[-1], meta={"style": STYLE.name, "color": STYLE.color})
    return folders


def correct_as_on_the_page(folders: list[Path], weights: Path, max_strokes: int) -> list[dict]:
    """Replace each taught frame's mask.png (the truth, kept as truth.png) by the caregiver's
    correction; per frame: strokes, IoU before and after."""
    from benchmarks.caregiver import correct, iou
    from services.segmenter.mask_suggestion import suggest_mask
    from services.segmenter.segment import Segmenter
    from training.datasets import read_mask, read_rgb

    segmenter = Segmenter.from_weights(weights)
    rows = []
    for f in folders:
        rgb = read_rgb(f / "rgb.png")
        truth = read_mask(f / "mask.png", rgb.shape[:2])
        depth = cv2.imread(str(f / "depth.png"), cv2.IMREAD_UNCHANGED)
        K = np.array(json.loads((f / "camera.json").read_text())["K"])
        result = segmenter.segment_image(rgb, depth, K, faces=False)
        suggested = suggest_mask(rgb, depth, result.mask, result.probability, result.mask)
        corrected, strokes = correct(suggested, truth, max_strokes)
        (f / "mask.png").rename(f / "truth.png")
        cv2.imwrite(str(f / "mask.png"), corrected.astype(np.uint8) * 255)
        rows.append({"frame": f.name, "network_iou": round(iou(result.mask, truth), 3), "suggested_iou": round(iou(suggested, truth), 3),
                     "strokes": len(strokes), "corrected_iou": round(iou(corrected, truth), 3)})
    return rows


def score(weights: Path, folders: list[Path], seconds: float) -> tuple[float, float, float]:
    """With `weights`: the mean IoU over the frames of the network's hair (probability > 0.5) and
    of the published mask (refined with depth, each frame alone), and the frames/s of the whole
    pipeline on one thread."""
    import torch

    from benchmarks.segmenter import timed
    from services.segmenter.segment import Segmenter
    from training.datasets import read_mask, read_rgb
    from training.metrics import mask_score, mean_score

    torch.set_num_threads(1)
    segmenter = Segmenter.from_weights(weights)
    frames = [(rgb, read_mask(f / "mask.png", rgb.shape[:2])) for f in folders for rgb in [read_rgb(f / "rgb.png")]]
    live = [(rgb, cv2.imread(str(f / "depth.png"), cv2.IMREAD_UNCHANGED), np.array(json.loads((f / "camera.json").read_text())["K"]))
            for f, (rgb, _) in zip(folders, frames)]
    iou = mean_score(mask_score(segmenter.frame_probability(rgb)[0] > 0.5, truth) for rgb, truth in frames).iou
    published = mean_score(mask_score(segmenter.segment_image(rgb, depth, K, faces=False).mask, truth)
                           for (rgb, depth, K), (_, truth) in zip(live, frames)).iou
    n = itertools.count()

    def one() -> None:
        rgb, depth, K = live[next(n) % len(live)]
        segmenter.segment_frame(rgb, time.monotonic_ns(), depth, K, 0.001)

    return iou, published, timed("frame", 1, one, seconds)["frames_per_s"]


def main(argv: list[str] | None = None) -> int:
    from services.segmenter.model import DEFAULT_WEIGHTS_PATH

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, required=True, help="folder for the frames and the taught weights")
    p.add_argument("--teach", type=int, default=5, help="frames taught (the last is held out to pick the epoch)")
    p.add_argument("--eval", type=int, default=20, help="other frames scored")
    p.add_argument("--minutes", type=float, default=10.0)
    p.add_argument("--epochs", type=int, default=200)
    p.add_argument("--per-epoch", type=int, default=64)
    p.add_argument("--strokes", type=int, default=10, help="the caregiver's brush strokes per frame, at most")
    p.add_argument("--seconds", type=float, default=5.0, help="length of each timed run")
    p.add_argument("--weights", type=Path, default=DEFAULT_WEIGHTS_PATH)
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    taught = render_person(args.out / "taught", args.teach, True, seed=1)
    corrections = correct_as_on_the_page(taught, args.weights, args.strokes)
    others = render_person(args.out / "others", args.eval, False, seed=2)
    before, before_mask, before_hz = score(args.weights, others, args.seconds)
    new = args.out / "taught.pt"
    started = time.monotonic()
    subprocess.run([sys.executable, "-m", "tools.cli", "teach", str(args.out / "taught"), "--out", str(new),
                    "--weights", str(args.weights), "--minutes", str(args.minutes), "--epochs", str(args.epochs), "--per-epoch", str(args.per_epoch)],
                   check=True, env=os.environ | {"OMP_NUM_THREADS": str(os.cpu_count())}, stdout=sys.stderr)  # --json: one line out
    minutes = (time.monotonic() - started) / 60
    after, after_mask, after_hz = score(new, others, args.seconds)
    result = {"person": dataclasses.asdict(STYLE) | {"skin_rgb": SKIN.tolist(), "wall_rgb": WALL.tolist()},
              "taught_frames": args.teach, "corrections": corrections, "other_frames": args.eval, "teach_minutes": round(minutes, 2), "cpus": os.cpu_count(),
              "iou_before": round(before, 4), "iou_after": round(after, 4),
              "share_of_distance_to_1": round((after - before) / max(1e-9, 1 - before), 3),
              "mask_iou_before": round(before_mask, 4), "mask_iou_after": round(after_mask, 4),
              "mask_share_of_distance_to_1": round((after_mask - before_mask) / max(1e-9, 1 - before_mask), 3),
              "frames_per_s_before": round(before_hz, 1), "frames_per_s_after": round(after_hz, 1)}
    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key:>24}: {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
