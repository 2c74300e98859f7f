"""Does the camera's neatness (services/planner/hair_neatness.py) follow the simulator's ground truth?

For each style and teasing, the simulated person (still) is rendered from behind and from the
left, before and after the back of the head is combed (`sim_world.figures.comb_back_of_head`: 3
passes of 8 strokes along the groomed flow). Per frame: the camera score on the ground-truth hair
mask, and its mean over the cells under the comb's swaths (the strokes projected into the view),
and the simulator's misalignment (mean angle of the strands to the groomed flow, degrees) and
aligned fraction. Printed: each frame's figures, whether combing raised the camera scores where
it lowered the misalignment, and the rank correlation between camera score and ground-truth
alignment over the frames of one style and view (different teasings, before and after).

    python -m studies.camera_neatness [--styles medium-straight,long-wavy] [--teased 0,0.4,0.8] [--views back,left]
"""

from __future__ import annotations

import argparse

import cv2
import numpy as np

from services.planner.hair_neatness import Neatness, hair_neatness
from services.planner.structure_tensor import find_orientations
from sim_world.figures import comb_back_of_head
from sim_world.style import HairStyle
from sim_world.world import World


def camera_neatness(world: World, view: str) -> Neatness:
    frame = world.render(view)
    grey = cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2GRAY)
    return hair_neatness(find_orientations(grey), frame.hair_mask.astype(bool))


def covered_cells(world: World, view: str, strokes: list[np.ndarray], cells_shape: tuple[int, int], cell_px: int,
                  width_m: float = 0.05) -> np.ndarray:
    """(rows, cols) bool: the cells at least half under the comb's swaths as the camera sees them."""
    camera = world.camera(view)
    covered = np.zeros((camera.height, camera.width), np.uint8)
    for poses in strokes:
        pixels, depth = camera.project(poses[:, :3, 3])
        seen = depth > 0
        if seen.sum() < 2:
            continue
        thickness = max(1, int(round(width_m * camera.K[0, 0] / float(np.median(depth[seen])))))
        cv2.polylines(covered, [np.round(pixels[seen]).astype(np.int32)], False, 1, thickness)
    rows, cols = cells_shape
    share = covered[: rows * cell_px, : cols * cell_px].reshape(rows, cell_px, cols, cell_px).mean(axis=(1, 3))
    return share >= 0.5


def ranks(values: list[float]) -> np.ndarray:
    return np.argsort(np.argsort(values)).astype(float)


def spearman(a: list[float], b: list[float]) -> float:
    ra, rb = ranks(a), ranks(b)
    return float(np.corrcoef(ra, rb)[0, 1]) if len(a) > 2 else float("nan")


def run(styles: list[str], teased: list[float], views: list[str], seed: int = 0) -> list[dict]:
    rows = []
    for style in styles:
        for tease in teased:
            world = World(HairStyle.parse(style, color="brown", teased=tease), seed, randomize="none", motion=0.0)
            before = {view: camera_neatness(world, view) for view in views}
            truth_before = world.neatness()
            strokes = comb_back_of_head(world)
            truth_after = world.neatness()
            for view in views:
                after = camera_neatness(world, view)
                swath = covered_cells(world, view, strokes, after.cells.shape, after.cell_px)
                swath &= ~np.isnan(before[view].cells) & ~np.isnan(after.cells)
                for stage, neat, truth in (("before", before[view], truth_before), ("after", after, truth_after)):
                    rows.append({"style": style, "teased": tease, "stage": stage, "view": view, "camera": neat.score,
                                 "camera_swath": float(np.mean(neat.cells[swath])) if swath.any() else float("nan"),
                                 "swath_cells": int(swath.sum()), "misalignment_deg": truth["misalignment_deg"],
                                 "aligned_fraction": truth["aligned_fraction"]})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--styles", default="medium-straight,long-wavy")
    parser.add_argument("--teased", default="0,0.4,0.8")
    parser.add_argument("--views", default="back,left")
    args = parser.parse_args()
    styles, views = args.styles.split(","), args.views.split(",")
    rows = run(styles, [float(t) for t in args.teased.split(",")], views)
    print("| style | teased | stage | view | camera score | in the swaths (cells) | misalignment (deg) | aligned fraction |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['style']} | {r['teased']:.1f} | {r['stage']} | {r['view']} | {r['camera']:.3f} | "
              f"{r['camera_swath']:.3f} ({r['swath_cells']}) | {r['misalignment_deg']:.1f} | {r['aligned_fraction']:.2f} |")
    agree = agree_swath = total = 0
    for r in rows:
        if r["stage"] == "after":
            before = next(b for b in rows if b["stage"] == "before" and all(b[k] == r[k] for k in ("style", "teased", "view")))
            if r["misalignment_deg"] < before["misalignment_deg"] - 0.5:
                total += 1
                agree += r["camera"] > before["camera"]
                agree_swath += r["camera_swath"] > before["camera_swath"]
    print(f"\ncombing lowered the misalignment in {total} frames; the camera score rose in {agree} of them, "
          f"its mean over the cells under the comb's swaths in {agree_swath}")
    for style in styles:
        for view in views:
            mine = [r for r in rows if r["style"] == style and r["view"] == view]
            rho = spearman([r["camera"] for r in mine], [-r["misalignment_deg"] for r in mine])
            print(f"{style}, {view}: rank correlation of camera score with alignment over {len(mine)} frames: {rho:+.2f}")


if __name__ == "__main__":
    main()
