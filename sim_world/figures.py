"""The figures of docs/sim.md: a contact sheet of every style x colour x view, and combing before/after."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from .camera import VIEWS
from .head import HeadParams
from .strokes import surface_stroke, to_base
from .style import COLORS, CURLS, LENGTHS, HairStyle
from .world import World

_CROP = (slice(30, 420), slice(125, 515))  # rows, columns around the head at the default distance


def _thumb(rgb: np.ndarray, size: int) -> np.ndarray:
    return cv2.resize(rgb[_CROP], (size, size), interpolation=cv2.INTER_AREA)


def _label(img: np.ndarray, text: str, org: tuple[int, int], scale: float = 0.4) -> None:
    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, (20, 20, 20), 1, cv2.LINE_AA)


def contact_sheet(path: Path, seed: int = 0, size: int = 96) -> Path:
    """Rows: LENGTH-CURL; columns: colour x view. Teased 0.3, the studio look (no randomisation)."""
    head_w, head_h = 110, 34
    sheet = np.full(
        (head_h + len(LENGTHS) * len(CURLS) * size, head_w + len(COLORS) * len(VIEWS) * size, 3), 255, np.uint8
    )
    for c, colour in enumerate(COLORS):
        for v, view in enumerate(VIEWS):
            _label(sheet, f"{colour} {view}", (head_w + (c * len(VIEWS) + v) * size + 4, 22), 0.33)
    for r, (length, curl) in enumerate((length, curl) for length in LENGTHS for curl in CURLS):
        _label(sheet, f"{length}-{curl}", (4, head_h + r * size + size // 2))
        for c, colour in enumerate(COLORS):
            world = World(
                HairStyle(length=length, curl=curl, color=colour, teased=0.3),
                seed + r * 10 + c,
                randomize="none",
                motion=0.0,
            )
            for v, view in enumerate(VIEWS):
                x, y = head_w + (c * len(VIEWS) + v) * size, head_h + r * size
                sheet[y : y + size, x : x + size] = _thumb(world.render(view).rgb, size)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_PNG_COMPRESSION, 9])
    return path


def comb_back_of_head(world: World, passes: int = 3, width_m: float = 0.05, across: bool = False) -> list[np.ndarray]:
    """Comb the back of the head with parallel strokes along (or across) the groomed flow; the
    strokes' comb poses (each (N, 4, 4), base frame)."""
    s = world.head.params.scale
    strokes = []
    for _ in range(passes):
        for y in np.linspace(-0.07, 0.07, 8) * s:
            start = np.array([-0.06, y, 0.10]) * s if not across else np.array([-0.09, 0.0, 0.09 - abs(y)]) * s
            poses, times = to_base(surface_stroke(world.head, world.style, start, 0.2 * s, 0.003, across=across), world.head_pose(0.0))
            world.apply_stroke(poses, times, width_m, 0.03)
            strokes.append(poses)
    return strokes


def combing_figure(path: Path, seed: int = 0) -> tuple[dict[str, float], dict[str, float]]:
    """Teased medium hair from behind and from the left, before and after combing; returns the
    neatness before and after."""
    world = World(HairStyle.parse("medium-straight", color="brown", teased=0.8), seed, randomize="none", motion=0.0)
    before = [world.render(view).rgb[_CROP] for view in ("back", "left")]
    n_before = world.neatness()
    comb_back_of_head(world)
    after = [world.render(view).rgb[_CROP] for view in ("back", "left")]
    n_after = world.neatness()
    grid = np.vstack([np.hstack(before), np.hstack(after)])
    grid = cv2.resize(grid, (grid.shape[1] * 3 // 4, grid.shape[0] * 3 // 4), interpolation=cv2.INTER_AREA)
    for i, (label, n) in enumerate((("before", n_before), ("after", n_after))):
        _label(
            grid,
            f"{label}: misalignment {n['misalignment_deg']:.1f} deg, aligned {n['aligned_fraction']:.2f}",
            (6, 16 + i * grid.shape[0] // 2),
            0.45,
        )
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), cv2.cvtColor(grid, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_PNG_COMPRESSION, 9])
    return n_before, n_after


def randomization_sheet(path: Path, seed: int = 0, count: int = 8) -> Path:
    """Dataset-like samples at full randomisation (random style, head, view offset, room, light)."""
    tiles = []
    for i in range(count):
        rng = np.random.default_rng([seed, i])
        world = World(
            HairStyle.sample(rng), int(rng.integers(2**31)), HeadParams.sample(rng), randomize="full", view_jitter=True
        )
        tiles.append(
            cv2.resize(world.render(str(rng.choice(VIEWS)), 1.0).rgb, (240, 180), interpolation=cv2.INTER_AREA)
        )
    grid = np.vstack([np.hstack(tiles[r * 4 : r * 4 + 4]) for r in range(count // 4)])
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), cv2.cvtColor(grid, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_PNG_COMPRESSION, 9])
    return path


def ground_truth_figure(path: Path, seed: int = 0) -> Path:
    """One frame: colour, Kinect depth, hair mask, orientation (hue) weighted by confidence."""
    world = World(HairStyle.parse("long-wavy", color="auburn", teased=0.3), seed)
    f = world.render("left", 0.5)
    depth = np.clip((f.depth_mm.astype(np.float32) - 600.0) / 600.0, 0.0, 1.0)
    depth = cv2.applyColorMap((255 * (1 - depth)).astype(np.uint8), cv2.COLORMAP_VIRIDIS)[..., ::-1]
    depth[f.depth_mm == 0] = 0
    mask = np.repeat(f.hair_mask[..., None] * 255, 3, axis=2).astype(np.uint8)
    hue = np.nan_to_num(f.orientation / np.pi * 180.0).astype(np.uint8)
    hsv = np.dstack([hue, np.full_like(hue, 255), (255 * f.orientation_confidence).astype(np.uint8)])
    orient = cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB)
    tiles = [img[_CROP] for img in (f.rgb, depth, mask, orient)]
    grid = cv2.resize(np.hstack(tiles), (4 * 260, 260), interpolation=cv2.INTER_AREA)
    for i, label in enumerate(("rgb", "depth (Kinect model)", "hair mask", "orientation x confidence")):
        cv2.putText(grid, label, (i * 260 + 6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    cv2.imwrite(str(path), cv2.cvtColor(grid, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_PNG_COMPRESSION, 9])
    return path
