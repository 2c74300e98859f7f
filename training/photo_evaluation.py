"""`hairbot eval-photos`: the segmenter on real photographs, as `hairbot segment` runs it (RGB only,
one image, the shipped weights unless told otherwise), scored against hair masks and, where
given, face masks.

    hairbot eval-photos [DIR] [--package-photos] [--figaro ROOT] [--celebamask ROOT] [--split test]
                        [--limit N] [--weights W.pt] [--outline] --out OUT

Sources (any together):
- DIR, a folder of your own labelled pictures: NAME.jpg|jpeg|png with NAME.hair.png (nonzero =
  hair) and optionally NAME.face.png (nonzero = the face's skin);
- `--package-photos`: the two portraits that ship inside installed packages (scikit-image's
  astronaut, matplotlib's Grace Hopper), with this project's hand-drawn labels
  (training/package_photo_labels.json, polygons; never trained on);
- `--figaro ROOT` (hair masks) and `--celebamask ROOT` (hair and skin masks: the skin is the
  face), their `--split` (default test), at most `--limit` images each (default 200).

Per photograph: hair IoU (hair minus face), the share of the face marked as hair, the share of
the rest (neither hair nor face) marked as hair; their means. Writes OUT/photos.md, OUT/photos.json
and OUT/photos.png (predicted hair tinted cyan, the true hair outlined yellow, the face magenta).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np

from training.datasets import TEST, celebamask_hq, figaro1k, read_mask, read_rgb

LABELS = Path(__file__).with_name("package_photo_labels.json")
IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png")


@dataclass(frozen=True)
class LabelledPhoto:
    name: str
    rgb: np.ndarray  # uint8 (H, W, 3)
    hair: np.ndarray  # bool (H, W)
    face: np.ndarray | None  # bool (H, W), None: not labelled


@dataclass(frozen=True)
class PhotoScore:
    name: str
    hair_iou: float
    face_marked: float  # NaN without a face label
    rest_marked: float
    hair_px: int
    face_px: int


def score_photo(predicted: np.ndarray, photo: LabelledPhoto) -> PhotoScore:
    """The three shares for one photograph (predicted: bool hair mask of its size)."""
    face = photo.face if photo.face is not None else np.zeros_like(photo.hair)
    hair = photo.hair & ~face
    rest = ~hair & ~face
    union = int((predicted | hair).sum())
    iou = (predicted & hair).sum() / union if union else 1.0
    face_marked = (predicted & face).sum() / face.sum() if photo.face is not None and face.any() else math.nan
    return PhotoScore(photo.name, float(iou), float(face_marked), float((predicted & rest).sum() / max(rest.sum(), 1)),
                      int(hair.sum()), int(face.sum()))


def folder_photos(folder: Path) -> list[LabelledPhoto]:
    """NAME.jpg|jpeg|png with NAME.hair.png (and optionally NAME.face.png) in `folder`."""
    out = []
    for path in sorted(folder.iterdir()):
        if path.suffix.lower() not in IMAGE_SUFFIXES or path.name.endswith((".hair.png", ".face.png")):
            continue
        hair_path, face_path = path.with_name(path.stem + ".hair.png"), path.with_name(path.stem + ".face.png")
        if not hair_path.is_file():
            continue
        rgb = read_rgb(path)
        face = read_mask(face_path, rgb.shape[:2]) if face_path.is_file() else None
        out.append(LabelledPhoto(path.stem, rgb, read_mask(hair_path, rgb.shape[:2]), face))
    if not out:
        raise FileNotFoundError(f"{folder}: no NAME.jpg|png with a NAME.hair.png beside it")
    return out


def _polygons(polygons: list, shape: tuple[int, int]) -> np.ndarray:
    mask = np.zeros(shape, np.uint8)
    for polygon in polygons:
        cv2.fillPoly(mask, [np.array(polygon, np.int32)], 1)
    return mask > 0


def package_photo_paths() -> dict[str, Path]:
    """Where the two package portraits are installed (scikit-image, matplotlib)."""
    try:
        import matplotlib
        import skimage
    except ImportError:
        raise RuntimeError("--package-photos needs scikit-image and matplotlib installed") from None
    return {"astronaut": Path(skimage.__file__).parent / "data" / "astronaut.png",
            "grace_hopper": Path(matplotlib.__file__).parent / "mpl-data" / "sample_data" / "grace_hopper.jpg"}


def package_photos() -> list[LabelledPhoto]:
    """The package portraits with the shipped polygon labels."""
    labels, out = json.loads(LABELS.read_text()), []
    for name, path in package_photo_paths().items():
        rgb = read_rgb(path)
        shape = rgb.shape[:2]
        out.append(LabelledPhoto(name, rgb, _polygons(labels[name]["hair"], shape), _polygons(labels[name]["face"], shape)))
    return out


def dataset_photos(data, limit: int) -> list[LabelledPhoto]:
    """Up to `limit` images of a Figaro1k / CelebAMask-HQ split (their face: CelebAMask-HQ's skin mask)."""
    out = []
    for i in range(min(limit, len(data))):
        files = data.files[i]
        sample = data[i]
        skin = files.mask.with_name(files.mask.name.replace("_hair", "_skin")) if files.mask is not None else None
        face = read_mask(skin, sample.mask.shape) if skin is not None and skin.is_file() else None
        out.append(LabelledPhoto(f"{sample.meta.get('source', 'data')}:{files.rgb.stem}", sample.rgb, sample.mask, face))
    return out


def _mean(values: list[float]) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return float(np.mean(finite)) if finite else math.nan


def markdown(scores: list[PhotoScore], weights: str) -> str:
    lines = [f"Real photographs through `hairbot segment` (RGB only), weights `{weights}`:", "",
             "| photograph | hair IoU | face marked as hair | rest marked as hair |", "|---|---|---|---|"]
    for s in scores:
        face = "-" if math.isnan(s.face_marked) else f"{s.face_marked:.1%}"
        lines.append(f"| {s.name} | {s.hair_iou:.3f} | {face} | {s.rest_marked:.1%} |")
    face = _mean([s.face_marked for s in scores])
    lines.append(f"| mean of {len(scores)} | {_mean([s.hair_iou for s in scores]):.3f} | "
                 f"{'-' if math.isnan(face) else f'{face:.1%}'} | {_mean([s.rest_marked for s in scores]):.1%} |")
    return "\n".join(lines) + "\n"


def tile(photo: LabelledPhoto, predicted: np.ndarray, height: int = 300) -> np.ndarray:
    out = photo.rgb.copy()
    out[predicted] = (0.5 * out[predicted] + (0, 110, 127)).astype(np.uint8)
    for region, colour in ((photo.hair, (255, 220, 0)), (photo.face, (255, 0, 255))):
        if region is not None:
            contours = cv2.findContours(region.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)[0]
            cv2.drawContours(out, contours, -1, colour, max(1, photo.rgb.shape[0] // 250))
    scale = height / out.shape[0]
    return cv2.resize(out, (round(out.shape[1] * scale), height), interpolation=cv2.INTER_AREA)


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("eval-photos", help="score the segmenter on labelled real photographs",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("folder", nargs="?", type=Path, help="NAME.jpg|png + NAME.hair.png [+ NAME.face.png]")
    p.add_argument("--package-photos", action="store_true", help="the astronaut and Grace Hopper, with the shipped labels")
    p.add_argument("--figaro", type=Path, help="Figaro1k root (Original/, GT/)")
    p.add_argument("--celebamask", type=Path, help="CelebAMask-HQ root")
    p.add_argument("--split", default=TEST, help="split of Figaro1k / CelebAMask-HQ (default %(default)s)")
    p.add_argument("--limit", type=int, default=200, help="at most this many images per data set")
    p.add_argument("--weights", type=Path, help="weights file (default: the shipped one)")
    p.add_argument("--outline", action="store_true", help="with the weights' outline refiner")
    p.add_argument("--out", required=True, type=Path, help="folder for photos.md, photos.json, photos.png")
    p.set_defaults(func=run)


def _photos(args: argparse.Namespace) -> list[LabelledPhoto]:
    photos = folder_photos(args.folder) if args.folder else []
    photos += package_photos() if args.package_photos else []
    photos += dataset_photos(figaro1k(args.figaro).split(args.split), args.limit) if args.figaro else []
    photos += dataset_photos(celebamask_hq(args.celebamask).split(args.split), args.limit) if args.celebamask else []
    return photos


def run(args: argparse.Namespace) -> int:
    from services.segmenter.model import DEFAULT_WEIGHTS_PATH, WeightsNotFoundError
    from services.segmenter.segment import Segmenter

    try:
        photos = _photos(args)
        segmenter = Segmenter.from_weights(args.weights or DEFAULT_WEIGHTS_PATH, outline=args.outline)
    except (OSError, RuntimeError, ValueError, WeightsNotFoundError) as error:
        print(f"hairbot eval-photos: error: {error}", file=sys.stderr)
        return 2
    if not photos:
        print("hairbot eval-photos: error: no photographs: give a FOLDER, --package-photos, --figaro or --celebamask",
              file=sys.stderr)
        return 2
    scores, tiles = [], []
    for photo in photos:
        predicted = segmenter.segment_image(photo.rgb).mask
        scores.append(score_photo(predicted, photo))
        if len(tiles) < 12:
            tiles.append(tile(photo, predicted))
    weights = str(args.weights or DEFAULT_WEIGHTS_PATH)
    args.out.mkdir(parents=True, exist_ok=True)
    table = markdown(scores, weights)
    (args.out / "photos.md").write_text(table)
    (args.out / "photos.json").write_text(json.dumps({"weights": weights, "photos": [asdict(s) for s in scores]},
                                                     indent=1, allow_nan=True))
    cv2.imwrite(str(args.out / "photos.png"), cv2.cvtColor(np.hstack(tiles), cv2.COLOR_RGB2BGR))
    print(table)
    return 0
