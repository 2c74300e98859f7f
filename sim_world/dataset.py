"""Batch generation of a training / evaluation set from the simulated world.

Layout under the output folder:
  dataset.json            what made it: count, seed, splits, views, randomisation, layout version
  index.jsonl             one JSON object per sample: id, split, dir, style, color, parting, flow,
                          teased, view, world_seed, t
  {split}/{id}/           one frame folder per sample (frame_io.py: rgb.png, depth.png, mask.png, face.png, clothes.png, ...)
Sample i is drawn from a generator seeded with (seed, i), so any sample can be regenerated alone
and a bigger set made with the same seed starts with the same samples.
"""

from __future__ import annotations

import json
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from .camera import VIEWS
from .face_truth import clothes_truth, face_truth
from .frame_io import write_frame
from .head import HeadParams
from .style import HairStyle
from .world import World

LAYOUT_VERSION = 1


def parse_splits(text: str) -> dict[str, float]:
    """ "train=0.8,val=0.1,test=0.1" -> fractions summing to 1."""
    splits: dict[str, float] = {}
    for part in text.split(","):
        name, _, value = part.partition("=")
        if not name.strip() or not value:
            raise ValueError(f"split {part!r} is not NAME=FRACTION")
        splits[name.strip()] = float(value)
    total = sum(splits.values())
    if total <= 0 or any(v < 0 for v in splits.values()):
        raise ValueError(f"split fractions must be non-negative with a positive sum: {text!r}")
    return {k: v / total for k, v in splits.items()}


def _sample(args: tuple[Path, int, int, dict[str, float], tuple[str, ...], str, float]) -> dict[str, object]:
    out, i, seed, splits, views, randomize, density = args
    rng = np.random.default_rng([seed, i])
    split = str(rng.choice(list(splits), p=list(splits.values())))
    style = HairStyle.sample(rng, density=density)
    head = HeadParams.sample(rng)
    view = str(rng.choice(views))
    world_seed, t = int(rng.integers(2**31)), float(rng.uniform(0.0, 20.0))
    world = World(style, world_seed, head, randomize=randomize, view_jitter=True)
    frame = world.render(view, t)
    record: dict[str, object] = {
        "id": f"{i:06d}",
        "split": split,
        "dir": f"{split}/{i:06d}",
        "style": style.name,
        "color": style.color,
        "parting": style.parting,
        "flow": style.flow,
        "teased": round(style.teased, 3),
        "view": view,
        "world_seed": world_seed,
        "t": t,
    }
    write_frame(frame, out / split / f"{i:06d}", meta={k: record[k] for k in ("style", "color", "world_seed")},
                face=face_truth(world.head, frame), clothes=clothes_truth(world.head, frame))
    return record


def generate_dataset(
    out: Path,
    count: int,
    seed: int = 0,
    splits: dict[str, float] | None = None,
    views: tuple[str, ...] = VIEWS,
    randomize: str = "full",
    density: float = 1.0,
    workers: int = 1,
) -> Path:
    """Write `count` samples under `out` (layout above); returns the index file's path."""
    splits = splits or {"train": 0.8, "val": 0.1, "test": 0.1}
    out.mkdir(parents=True, exist_ok=True)
    jobs = [(out, i, seed, splits, tuple(views), randomize, density) for i in range(count)]
    if workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            records = list(pool.map(_sample, jobs))
    else:
        records = [_sample(job) for job in jobs]
    index = out / "index.jsonl"
    index.write_text("".join(json.dumps(r) + "\n" for r in records))
    (out / "dataset.json").write_text(
        json.dumps(
            {
                "layout_version": LAYOUT_VERSION,
                "count": count,
                "seed": seed,
                "splits": splits,
                "views": list(views),
                "randomize": randomize,
                "density": density,
                "made_by": "hairbot sim dataset",
            },
            indent=1,
        )
    )
    return index
