"""`hairbot eval-photos`: the scores on hand-made masks, the folder layout, the command itself."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from training.photo_evaluation import LabelledPhoto, folder_photos, package_photos, score_photo

ROOT = Path(__file__).resolve().parents[2]


def test_the_three_shares():
    hair, face = np.zeros((10, 10), bool), np.zeros((10, 10), bool)
    hair[:4], face[4:7] = True, True
    photo = LabelledPhoto("p", np.zeros((10, 10, 3), np.uint8), hair, face)
    predicted = np.zeros((10, 10), bool)
    predicted[:4, :5] = True  # half the hair
    predicted[4, :] = True  # a third of the face
    predicted[9, :3] = True  # 3 of the 30 other pixels
    s = score_photo(predicted, photo)
    assert s.hair_iou == pytest.approx(20 / 53) and s.face_marked == pytest.approx(1 / 3)
    assert s.rest_marked == pytest.approx(3 / 30) and (s.hair_px, s.face_px) == (40, 30)
    assert math.isnan(score_photo(predicted, LabelledPhoto("p", photo.rgb, hair, None)).face_marked)


def test_a_folder_pairs_each_picture_with_its_masks(tmp_path):
    for name, face in (("a", True), ("b", False)):
        cv2.imwrite(str(tmp_path / f"{name}.jpg"), np.full((20, 30, 3), 90, np.uint8))
        cv2.imwrite(str(tmp_path / f"{name}.hair.png"), np.full((20, 30), 255, np.uint8))
        if face:
            cv2.imwrite(str(tmp_path / f"{name}.face.png"), np.zeros((20, 30), np.uint8))
    cv2.imwrite(str(tmp_path / "unlabelled.png"), np.zeros((20, 30, 3), np.uint8))
    photos = folder_photos(tmp_path)
    assert [p.name for p in photos] == ["a", "b"] and photos[0].face is not None and photos[1].face is None
    assert photos[0].hair.all() and photos[0].rgb.shape == (20, 30, 3)


def test_the_package_photos_labels_cover_a_face_and_hair_above_it():
    photos = {p.name: p for p in package_photos()}
    assert set(photos) == {"astronaut", "grace_hopper"}
    for p in photos.values():
        assert 3000 < p.face.sum() < 60000 and p.hair.sum() > 1500
        assert np.nonzero(p.hair)[0].min() <= np.nonzero(p.face)[0].min(), "hair from the top of the face up"


def test_the_command_writes_its_table(tmp_path):
    cv2.imwrite(str(tmp_path / "p.png"), np.random.default_rng(0).integers(0, 255, (120, 160, 3), dtype=np.uint8))
    hair = np.zeros((120, 160), np.uint8)
    hair[:40] = 255
    cv2.imwrite(str(tmp_path / "p.hair.png"), hair)
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, "-m", "tools.cli", "eval-photos", str(tmp_path), "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    assert "| p |" in done.stdout and (out / "photos.png").is_file()
    assert json.loads((out / "photos.json").read_text())["photos"][0]["name"] == "p"
    missing = subprocess.run([sys.executable, "-m", "tools.cli", "eval-photos", "--out", str(out)],
                             cwd=ROOT, capture_output=True, text=True, timeout=120, check=False)
    assert missing.returncode == 2 and "no photographs" in missing.stderr
