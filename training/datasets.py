"""Labelled hair images for training and evaluation: one small interface, three sources.

A data set is a sequence of `Sample`s: colour uint8 RGB (H, W, 3), hair mask bool (H, W) of the
same size, and string metadata (`source`, `split`, and where known `style`, `color`, `view`).
`split` is "train", "test" (held out) or, for the simulated world, any other name it writes
(e.g. "val"). Files are read lazily, one sample at a time.

Sources and their layouts (the user downloads Figaro1k and CelebAMask-HQ; nothing is fetched):
- simulated world, written by `hairbot sim dataset --out DIR`: `DIR/index.jsonl` holds one JSON
  object per line with at least "dir" (the sample's folder, relative: rgb.png and mask.png in it)
  and "split" ("train" | "val" | "test" | ...); mask pixels > 0 are hair; every other field
  (style, color, view, ...) is kept as metadata (as a string).
- Figaro1k: `ROOT/Original/{Training,Testing}/FrameNNNNN-org.jpg` with
  `ROOT/GT/{Training,Testing}/FrameNNNNN-gt.pbm` (white = hair), paired by frame number; the
  archive's duplicates (`*(1).pbm`), `.DS_Store` and `__MACOSX` do not match and are skipped.
  Style from the frame number, 150 frames per class.
- CelebAMask-HQ: `ROOT/CelebA-HQ-img/{k}.jpg` (1024^2) and
  `ROOT/CelebAMask-HQ-mask-anno/{k // 2000}/{k:05d}_hair.png` (512^2, resized to the image). An
  image without a hair file has no visible hair (the annotators made files only for parts
  present), so its mask is empty. It has no official split: images 27000..29999 (the last
  10%) are "test".
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import cv2
import numpy as np

TRAIN = "train"
TEST = "test"
FIGARO_STYLES = ("straight", "wavy", "curly", "kinky", "braids", "dreadlocks", "short")
FIGARO_FRAMES_PER_STYLE = 150
FIGARO_SPLIT_DIRS = {"Training": TRAIN, "Testing": TEST}
CELEBAMASK_TEST_FROM = 27_000
CELEBAMASK_MASKS_PER_FOLDER = 2000


@dataclass(frozen=True)
class Sample:
    rgb: np.ndarray  # uint8 (H, W, 3)
    mask: np.ndarray  # bool (H, W), True = hair
    meta: Mapping[str, str]
    # bool (H, W) masks of other parts where the source knows them and they were asked for
    # (`FileDataset.with_parts`): "person" (everything nearer than the room), "face", "clothes"
    parts: Mapping[str, np.ndarray] = field(default_factory=dict)


class SampleSource(Protocol):
    """What training and evaluation read: indexable samples, metadata without decoding images."""

    def __len__(self) -> int: ...

    def __getitem__(self, index: int) -> Sample: ...

    def meta(self, index: int) -> Mapping[str, str]: ...


@dataclass(frozen=True)
class SampleFiles:
    """Where one sample lies. mask None: the image shows no hair."""

    rgb: Path
    mask: Path | None
    meta: Mapping[str, str] = field(default_factory=dict)
    parts: Mapping[str, Path] = field(default_factory=dict)  # "face", "clothes" masks; "depth_clean" (uint16 mm)


def read_rgb(path: Path) -> np.ndarray:
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise OSError(f"cannot read image {path}")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def read_mask(path: Path, shape: tuple[int, int]) -> np.ndarray:
    """Bool mask (pixels > 0), resized with nearest neighbour to `shape` (H, W) if it differs."""
    gray = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if gray is None:
        raise OSError(f"cannot read mask {path}")
    if gray.shape != shape:
        gray = cv2.resize(gray, (shape[1], shape[0]), interpolation=cv2.INTER_NEAREST)
    return gray > 0


# The room lies this much farther than the hair (the simulated torso is within ~0.3 m of the head).
PERSON_DEPTH_MARGIN_MM = 400


def person_mask(depth_clean_mm: np.ndarray, hair: np.ndarray) -> np.ndarray:
    """Everything nearer than the hair's median depth plus PERSON_DEPTH_MARGIN_MM: the person."""
    seen = depth_clean_mm[hair & (depth_clean_mm > 0)]
    if seen.size == 0:
        return np.zeros(hair.shape, bool)
    return (depth_clean_mm > 0) & (depth_clean_mm < np.median(seen) + PERSON_DEPTH_MARGIN_MM)


class FileDataset(Sequence[Sample]):
    """Samples stored as image files; metadata is available without reading any image."""

    def __init__(self, files: Sequence[SampleFiles], read_parts: bool = False) -> None:
        self.files = list(files)
        self.read_parts = read_parts

    def __len__(self) -> int:
        return len(self.files)

    def __getitem__(self, index: int) -> Sample:  # type: ignore[override]
        entry = self.files[index]
        rgb = read_rgb(entry.rgb)
        mask = read_mask(entry.mask, rgb.shape[:2]) if entry.mask else np.zeros(rgb.shape[:2], bool)
        parts: dict[str, np.ndarray] = {}
        if self.read_parts:
            for name, path in entry.parts.items():
                if name == "depth_clean":
                    depth = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
                    if depth is not None and depth.shape == mask.shape:
                        parts["person"] = person_mask(depth, mask)
                elif path.is_file():
                    parts[name] = read_mask(path, mask.shape)
        return Sample(rgb=rgb, mask=mask, meta=entry.meta, parts=parts)

    def with_parts(self) -> FileDataset:
        """The same samples, read with their part masks (for the realism augmentation)."""
        return FileDataset(self.files, read_parts=True)

    def meta(self, index: int) -> Mapping[str, str]:
        return self.files[index].meta

    def split(self, name: str) -> FileDataset:
        return FileDataset([f for f in self.files if f.meta.get("split") == name], self.read_parts)

    def __add__(self, other: FileDataset) -> FileDataset:
        return FileDataset(self.files + other.files, self.read_parts or other.read_parts)


def sim_folder(root: Path) -> FileDataset:
    """A folder written by `hairbot sim dataset` (layout in the module docstring)."""
    index_path = root / "index.jsonl"
    if not index_path.is_file():
        raise FileNotFoundError(f"{index_path} not found: write one with `hairbot sim dataset --out {root}`")
    files = []
    for number, line in enumerate(index_path.read_text().splitlines()):
        if not line.strip():
            continue
        sample = json.loads(line)
        if not isinstance(sample, dict) or not all(sample.get(k) for k in ("dir", "split")):
            raise ValueError(f"{index_path}: line {number + 1} needs 'dir' and 'split'")
        folder = root / sample["dir"]
        meta = {k: str(v) for k, v in sample.items() if k != "dir"}
        parts = {"face": folder / "face.png", "clothes": folder / "clothes.png", "depth_clean": folder / "depth_clean.png"}
        files.append(SampleFiles(rgb=folder / "rgb.png", mask=folder / "mask.png", meta={"source": "sim", **meta},
                                 parts=parts))
    return FileDataset(files)


def figaro_style(frame: int) -> str:
    """Figaro1k's class of frame 1..1050 (150 per class, in FIGARO_STYLES order)."""
    if not 1 <= frame <= FIGARO_FRAMES_PER_STYLE * len(FIGARO_STYLES):
        raise ValueError(f"Figaro1k frame {frame} is outside 1..1050")
    return FIGARO_STYLES[(frame - 1) // FIGARO_FRAMES_PER_STYLE]


def _frames(folder: Path, pattern: re.Pattern[str]) -> dict[int, Path]:
    """Frame number -> file, for files whose whole name matches (skips duplicates and junk)."""
    found = {}
    for path in folder.iterdir() if folder.is_dir() else ():
        match = pattern.fullmatch(path.name)
        if match and path.is_file():
            found[int(match.group(1))] = path
    return found


def figaro1k(root: Path) -> FileDataset:
    """Figaro1k at `root` (the folder holding Original/ and GT/)."""
    if not (root / "Original").is_dir() or not (root / "GT").is_dir():
        raise FileNotFoundError(f"{root} is not Figaro1k: expected {root}/Original and {root}/GT")
    files = []
    for folder, split in FIGARO_SPLIT_DIRS.items():
        images = _frames(root / "Original" / folder, re.compile(r"Frame(\d+)-org\.jpg"))
        masks = _frames(root / "GT" / folder, re.compile(r"Frame(\d+)-gt\.pbm"))
        for frame in sorted(images.keys() & masks.keys()):
            meta = {"source": "figaro1k", "split": split, "style": figaro_style(frame), "frame": str(frame)}
            files.append(SampleFiles(rgb=images[frame], mask=masks[frame], meta=meta))
    return FileDataset(files)


def celebamask_hq(root: Path) -> FileDataset:
    """CelebAMask-HQ at `root` (the folder holding CelebA-HQ-img/ and CelebAMask-HQ-mask-anno/)."""
    images = _frames(root / "CelebA-HQ-img", re.compile(r"(\d+)\.jpg"))
    if not images or not (root / "CelebAMask-HQ-mask-anno").is_dir():
        raise FileNotFoundError(
            f"{root} is not CelebAMask-HQ: expected {root}/CelebA-HQ-img/*.jpg and {root}/CelebAMask-HQ-mask-anno"
        )
    files = []
    for k, image in sorted(images.items()):
        mask = root / "CelebAMask-HQ-mask-anno" / str(k // CELEBAMASK_MASKS_PER_FOLDER) / f"{k:05d}_hair.png"
        split = TEST if k >= CELEBAMASK_TEST_FROM else TRAIN
        meta = {"source": "celebamask-hq", "split": split, "id": str(k)}
        files.append(SampleFiles(rgb=image, mask=mask if mask.is_file() else None, meta=meta))
    return FileDataset(files)
