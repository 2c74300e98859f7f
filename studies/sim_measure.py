"""Measurements quoted in docs/sim.md. Run from the repository root:

python -m studies.sim_measure orientation   # ground truth vs structure tensor, per style
python -m studies.sim_measure contact       # force against comb height over the scalp
python -m studies.sim_measure timing        # build / first-view / neatness / stroke times
python -m studies.sim_measure combing       # neatness after strokes along and across the flow
"""

from __future__ import annotations

import sys
import time

import numpy as np

from sim_world.figures import comb_back_of_head
from sim_world.strokes import surface_stroke, to_base
from sim_world.style import HairStyle
from sim_world.world import World
from studies.sim_structure_tensor import angle_difference, structure_tensor_orientation

CASES = [
    ("short-straight", "brown"),
    ("short-curly", "black"),
    ("medium-straight", "brown"),
    ("medium-wavy", "auburn"),
    ("long-straight", "grey"),
    ("long-wavy", "blond"),
    ("long-curly", "brown"),
]


def orientation() -> None:
    print("| style | colour | view | randomize | hair px (conf > 0.5) | median error deg | 75th pct deg |")
    print("|---|---|---|---|---|---|---|")
    for style, colour in CASES:
        for randomize in ("none", "full"):
            world = World(HairStyle.parse(style, color=colour, teased=0.2), seed=1, randomize=randomize, motion=0.0)
            for view in ("left", "back"):
                f = world.render(view)
                theta, _ = structure_tensor_orientation(f.rgb)
                sure = f.hair_mask & (f.orientation_confidence > 0.5)
                err = np.degrees(angle_difference(theta[sure], f.orientation[sure]))
                print(
                    f"| {style} | {colour} | {view} | {randomize} | {sure.sum()} | {np.median(err):.1f} | "
                    f"{np.percentile(err, 75):.1f} |"
                )


def contact() -> None:
    world = World(HairStyle.parse("medium-straight", color="brown", teased=0.2), seed=1, motion=0.0)
    print("| comb tips above scalp (mm) | force (N) |")
    print("|---|---|")
    for h_mm in (40, 20, 10, 5, 2, 0, -2, -5, -10):
        T = (
            world.head_pose()
            @ surface_stroke(world.head, world.style, np.array([-0.08, 0.0, 0.06]), 0.0, h_mm / 1e3)[0]
        )
        print(f"| {h_mm} | {world.contact_force(T).force_n:.2f} |")
    start = time.perf_counter()
    for _ in range(1000):
        world.contact_force(T)
    print(f"\ncontact_force: {(time.perf_counter() - start):.3f} ms per call (1000 calls)")


def timing() -> None:
    print("| style | strands x vertices | build s | first view s | neatness s | one 18 cm stroke s |")
    print("|---|---|---|---|---|---|")
    for style, colour in CASES:
        start = time.perf_counter()
        world = World(HairStyle.parse(style, color=colour, teased=0.5), seed=1)
        build = time.perf_counter() - start
        start = time.perf_counter()
        world.render("left")
        first = time.perf_counter() - start
        start = time.perf_counter()
        world.neatness()
        neat = time.perf_counter() - start
        poses = surface_stroke(world.head, world.style, np.array([-0.06, 0.0, 0.10]), 0.18, 0.003)
        start = time.perf_counter()
        world.apply_stroke(*to_base(poses, world.head_pose()), 0.05, 0.03)
        stroke = time.perf_counter() - start
        S, P = world.strands.points.shape[:2]
        print(f"| {style} | {S} x {P} | {build:.2f} | {first:.2f} | {neat:.2f} | {stroke:.2f} |")


def combing() -> None:
    print("| strokes (3 passes of 8, back of the head) | misalignment deg | aligned fraction | coherence |")
    print("|---|---|---|---|")
    for label, across in (("none", None), ("along the flow", False), ("across the flow", True)):
        world = World(HairStyle.parse("medium-straight", color="brown", teased=0.8), 0, randomize="none", motion=0.0)
        if across is not None:
            comb_back_of_head(world, across=across)
        n = world.neatness()
        print(f"| {label} | {n['misalignment_deg']:.1f} | {n['aligned_fraction']:.3f} | {n['coherence']:.3f} |")


if __name__ == "__main__":
    {"orientation": orientation, "contact": contact, "timing": timing, "combing": combing}[sys.argv[1]]()
