"""`hairbot eval-segmenter`: IoU/F1 per style, colour and view on a held-out simulated split, the
network's raw mask (probability > 0.5) beside the refined one (smoothing off: one image each), the
temporal smoothing's effect on noisy still streams (smoothing_study.py), and a picture of masks
overlaid. Writes a markdown table and a JSON file.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import cv2
import numpy as np

from services.segmenter.guided_upsampling import UPSAMPLINGS, upsampling_named
from services.segmenter.hair_roi import BOX_MARGIN, RoiBox, box_around, crop_to_input
from services.segmenter.refinement import RefinementConfig
from training.datasets import SampleSource, read_mask, read_rgb, sim_folder
from training.metrics import grouped_scores, isolated_error, mask_score, mean_score
from training.smoothing_study import smoothing_effect


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("eval-segmenter", help="IoU/F1 per style, colour and view on a held-out simulated split")
    p.add_argument("--sim-dir", required=True, type=Path, help="folder of `hairbot sim dataset`")
    p.add_argument("--split", default="test", help="split to score (default test)")
    p.add_argument("--weights", type=Path, default=None, help="weights file (default: the shipped one)")
    p.add_argument("--out", required=True, type=Path, help="folder for eval.md, eval.json, overlays.png")
    p.add_argument("--stream-frames", type=int, default=10, help="frames per noisy still stream for the smoothing study (0: skip it)")
    p.add_argument("--streams", type=int, default=20, help="held-out images turned into noisy streams")
    p.add_argument("--photos", nargs="*", type=Path, default=[], help="real photos (no labels) to segment into photos.png")
    p.add_argument("--addback-floor", type=float, default=None, metavar="P",
                   help="the refinement's least network probability for the depth/hue add-back (default %.2f; 0: the paper's rule)"
                   % RefinementConfig().addback_min_probability)
    p.add_argument("--upsampling", choices=UPSAMPLINGS, default="guided",
                   help="how the network's probability comes to full resolution (default %(default)s)")
    p.add_argument("--box-margin", type=float, default=BOX_MARGIN, metavar="M",
                   help="margin of the box the network sees, x the hair's size (default %(default)s; segment.py)")
    p.add_argument("--outline", action="store_true", help="with the weights' outline refiner (outline_refiner.py), as `[segmenter] outline = true`")
    p.set_defaults(func=run)


def _depth(folder: Path) -> tuple[np.ndarray | None, np.ndarray | None]:
    depth = cv2.imread(str(folder / "depth.png"), cv2.IMREAD_UNCHANGED)
    camera = folder / "camera.json"
    K = np.array(json.loads(camera.read_text())["K"]) if camera.is_file() else None
    return depth, K


def overlay(rgb: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """The colour image with the predicted hair tinted cyan."""
    out = rgb.copy()
    out[mask] = (0.5 * out[mask] + (0, 110, 127)).astype(np.uint8)
    return out


def resolution_ceiling(truth: np.ndarray, input_size: tuple[int, int], box: RoiBox) -> float:
    """IoU of the true mask after a round trip through the network's input size (area down,
    bilinear up, > 0.5) over `box`: the most a network at that input could score on this image
    with bilinear upsampling (the guided upsampling can pass it)."""
    small = cv2.resize(truth[box.slices].astype(np.float32), input_size, interpolation=cv2.INTER_AREA)
    back = np.zeros_like(truth)
    back[box.slices] = cv2.resize(small, (box.width, box.height), interpolation=cv2.INTER_LINEAR) > 0.5
    return mask_score(back, truth).iou


def perfect_network_ceiling(segmenter, rgb: np.ndarray, truth: np.ndarray, box: RoiBox) -> float:
    """IoU of the segmenter's own full-resolution steps (guided upsampling, the outline refiner
    if on) given a perfect network: the true mask area-averaged to the input over `box`, the box
    the segmenter chose (`SegmentationResult.roi`). What a better network alone could reach."""
    seen = crop_to_input(rgb, box, segmenter.input_size)
    small = cv2.resize(truth[box.slices].astype(np.float32), segmenter.input_size, interpolation=cv2.INTER_AREA)
    return mask_score(segmenter.full_resolution(rgb, box, seen, small) > 0.5, truth).iou


def pipeline_iou(segmenter, samples: SampleSource) -> float:
    """Mean IoU of the segmenter's per-frame probability > 0.5 (the "raw" column: the box from a
    coarse pass, the network, the guided upsampling) over `samples`."""
    return mean_score(mask_score(segmenter.frame_probability(s.rgb)[0] > 0.5, s.mask)
                      for s in (samples[i] for i in range(len(samples)))).iou


def evaluate(segmenter, data) -> tuple[dict, list[np.ndarray]]:
    raw, refined, metas, tiles = [], [], [], []
    ceilings: dict[str, list[float]] = {"whole frame": [], "hair box": [], "perfect network": []}
    isolated: list[float] = []
    for i, files in enumerate(data.files):
        rgb = read_rgb(files.rgb)
        truth = read_mask(files.mask, rgb.shape[:2])
        depth, K = _depth(files.rgb.parent)
        result = segmenter.segment_image(rgb, depth, K)
        ceilings["whole frame"].append(resolution_ceiling(truth, segmenter.input_size, RoiBox.whole(truth.shape)))
        box = box_around(truth, segmenter.input_size, BOX_MARGIN if segmenter.box_margin is None else segmenter.box_margin)
        ceilings["hair box"].append(resolution_ceiling(truth, segmenter.input_size, box or RoiBox.whole(truth.shape)))
        ceilings["perfect network"].append(perfect_network_ceiling(segmenter, rgb, truth, result.roi))
        isolated.append(isolated_error(result.probability > 0.5, truth))
        raw.append(mask_score(result.probability > 0.5, truth))
        refined.append(mask_score(result.mask, truth))
        metas.append(data.meta(i))
        if len(tiles) < 8:
            tile = overlay(rgb, result.mask)
            cv2.drawContours(tile, cv2.findContours(truth.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)[0], -1, (255, 200, 0), 2)
            tiles.append(cv2.resize(tile, (320, 240)))
    table = {"all": {"raw": mean_score(raw).__dict__, "refined": mean_score(refined).__dict__},
             "ceiling": {k: float(np.mean(v)) for k, v in ceilings.items()}, "isolated_error": float(np.mean(isolated))}
    for key in ("style", "color", "view"):
        r, f = grouped_scores(raw, metas, key), grouped_scores(refined, metas, key)
        table[key] = {v: {"raw": r[v].__dict__, "refined": f[v].__dict__} for v in f}
    return table, tiles


def _samples(data, count: int):
    """(rgb, depth, K, truth) of the first `count` images of a split."""
    for files in data.files[:count]:
        rgb = read_rgb(files.rgb)
        depth, K = _depth(files.rgb.parent)
        yield rgb, depth, K, read_mask(files.mask, rgb.shape[:2])


def markdown(table: dict, split: str, weights: str) -> str:
    lines = [f"Held-out split `{split}`, weights `{weights}`: mean IoU / F1 per image, raw network mask "
             "(probability > 0.5) and refined mask.", "", "| group | value | n | raw IoU | raw F1 | refined IoU | refined F1 |",
             "|---|---|---|---|---|---|---|"]
    rows = [("all", "all", table["all"])] + [(k, v, s) for k in ("style", "color", "view") for v, s in table[k].items()]
    for group, value, s in rows:
        lines.append(f"| {group} | {value} | {s['refined']['count']} | {s['raw']['iou']:.3f} | {s['raw']['f1']:.3f} | "
                     f"{s['refined']['iou']:.3f} | {s['refined']['f1']:.3f} |")
    if "ceiling" in table:
        c = table["ceiling"]
        lines += ["", "Resolution ceiling (the true masks through the network's input size and back bilinearly, mean "
                  "IoU: the most a perfect network could score with bilinear upsampling; the guided upsampling can "
                  f"pass it): whole frame {c['whole frame']:.3f}, box around the hair {c['hair box']:.3f}. With a perfect "
                  "network (the true mask area-averaged to the input over the segmenter's own box) and this upsampling: "
                  f"{c['perfect network']:.3f}."]
    if "isolated_error" in table:
        lines += ["", f"Raw error at isolated true pixels (a label that disagrees with >= 5 of its 8 neighbours; no smooth "
                  f"outline matches them): {table['isolated_error']:.4f} of the union per image, against "
                  f"{1.0 - table['all']['raw']['iou']:.4f} for all of the raw error."]
    if "smoothing" in table:
        sm = table["smoothing"]
        lines += ["", f"Temporal smoothing under frame-to-frame noise ({sm['streams']} still streams of {sm['frames']} noisy "
                  "frames; refined masks after the first 3 frames; flicker = share of pixels changing between frames):", "",
                  "| smoothing | IoU | flicker |", "|---|---|---|"]
        lines += [f"| {mode} | {sm[mode]['iou']:.3f} | {sm[mode]['flicker']:.4f} |" for mode in ("off", "on")]
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    from services.segmenter.model import DEFAULT_WEIGHTS_PATH
    from services.segmenter.segment import Segmenter

    weights = args.weights or DEFAULT_WEIGHTS_PATH
    data = sim_folder(args.sim_dir).split(args.split)
    if len(data) == 0:
        print(f"hairbot eval-segmenter: no samples in split {args.split!r} of {args.sim_dir}")
        return 1
    refinement = RefinementConfig() if args.addback_floor is None else RefinementConfig(addback_min_probability=args.addback_floor)
    segmenter = Segmenter.from_weights(weights, refinement=refinement, upsampling=upsampling_named(args.upsampling),
                                       outline=args.outline, box_margin=args.box_margin)
    table, tiles = evaluate(segmenter, data)
    if args.stream_frames > 1 and args.streams > 0:
        table["smoothing"] = smoothing_effect(segmenter, _samples(data, args.streams), args.stream_frames)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "eval.json").write_text(json.dumps(table, indent=1))
    (args.out / "eval.md").write_text(markdown(table, args.split, str(weights)))
    _write_grid(args.out / "overlays.png", tiles)
    if args.photos:
        shots = []
        for path in args.photos:
            rgb = read_rgb(path)
            scale = 480 / rgb.shape[0]
            rgb = cv2.resize(rgb, (int(rgb.shape[1] * scale) // 4 * 4, 480))
            shots.append(cv2.resize(overlay(rgb, segmenter.segment_image(rgb).mask), (320, 240)))
        _write_grid(args.out / "photos.png", shots)
    print(markdown(table, args.split, str(weights)))
    return 0


def _write_grid(path: Path, tiles: list[np.ndarray], columns: int = 4) -> None:
    blank = np.zeros_like(tiles[0])
    rows = [np.hstack(tiles[i:i + columns] + [blank] * (columns - len(tiles[i:i + columns])))
            for i in range(0, len(tiles), columns)]
    cv2.imwrite(str(path), cv2.cvtColor(np.vstack(rows), cv2.COLOR_RGB2BGR))
