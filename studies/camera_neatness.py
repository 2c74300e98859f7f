"""Does the camera's neatness (services/planner/hair_neatness.py) follow the simulator's ground truth?

For each style and teasing, the simulated person (still) is rendered from behind and from the
left, before and after the back of the head is combed (`sim_world.figures.comb_back_of_head`: 3
passes of 8 strokes along the groomed flow). Per frame: the camera score on the ground-truth hair
mask, and the simulator's misalignment (mean angle of the strands to the groomed flow, degrees)
and aligned fraction. Printed: each frame's figures, whether combing raised the camera score
where it lowered the misalignment, and the rank correlation between camera score and ground-truth
alignment over the frames of one style and view (different teasings, before and after).

    python -m studies.camera_neatness [--styles medium-straight,long-wavy] [--teased 0,0.4,0.8] [--views back,left]
"""

from __future__ import annotations

import argparse

import cv2
import numpy as np

from services.planner.hair_neatness import hair_neatness
from services.planner.structure_tensor import find_orientations
from sim_world.figures import comb_back_of_head
from sim_world.style import HairStyle
from sim_world.world import World


def camera_score(world: World, view: str) -> float:
    frame = world.render(view)
    grey = cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2GRAY)
    return hair_neatness(find_orientations(grey), frame.hair_mask.astype(bool)).score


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
            for stage in ("before", "after"):
                if stage == "after":
                    comb_back_of_head(world)
                truth = world.neatness()
                for view in views:
                    rows.append({"style": style, "teased": tease, "stage": stage, "view": view,
                                 "camera": camera_score(world, view), "misalignment_deg": truth["misalignment_deg"],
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
    print("| style | teased | stage | view | camera score | misalignment (deg) | aligned fraction |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['style']} | {r['teased']:.1f} | {r['stage']} | {r['view']} | {r['camera']:.3f} | "
              f"{r['misalignment_deg']:.1f} | {r['aligned_fraction']:.2f} |")
    agree = total = 0
    for r in rows:
        if r["stage"] == "after":
            before = next(b for b in rows if b["stage"] == "before" and all(b[k] == r[k] for k in ("style", "teased", "view")))
            if r["misalignment_deg"] < before["misalignment_deg"] - 0.5:
                total += 1
                agree += r["camera"] > before["camera"]
    print(f"\ncombing lowered the misalignment in {total} frames; the camera score rose in {agree} of them")
    for style in styles:
        for view in views:
            mine = [r for r in rows if r["style"] == style and r["view"] == view]
            rho = spearman([r["camera"] for r in mine], [-r["misalignment_deg"] for r in mine])
            print(f"{style}, {view}: rank correlation of camera score with alignment over {len(mine)} frames: {rho:+.2f}")


if __name__ == "__main__":
    main()
