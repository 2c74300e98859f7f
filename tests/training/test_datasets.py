"""The three data sources, read from tiny fake folders in their published layouts."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from training.datasets import TEST, TRAIN, celebamask_hq, figaro1k, figaro_style, sim_folder


def write_rgb(path: Path, rgb: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    assert cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))


def write_gray(path: Path, gray: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    assert cv2.imwrite(str(path), gray)


def test_sim_folder_reads_images_masks_and_metadata(sim_dir: Path) -> None:
    data = sim_folder(sim_dir)
    assert len(data) == 32 and len(data.split(TRAIN)) == 24 and len(data.split(TEST)) == 8
    sample = data[0]
    assert sample.rgb.dtype == np.uint8 and sample.rgb.shape == (72, 96, 3)
    assert sample.mask.dtype == bool and sample.mask.shape == (72, 96)
    # The hair blobs are reddish: the loader must hand back RGB, not OpenCV's BGR.
    assert sample.rgb[sample.mask][:, 0].mean() > sample.rgb[sample.mask][:, 2].mean() + 50
    assert data.meta(1) == {"source": "sim", "style": "curly", "color": "brown", "view": "left", "split": "train"}


def test_sim_folder_errors_name_the_fix(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="hairbot sim dataset"):
        sim_folder(tmp_path)
    (tmp_path / "index.jsonl").write_text(json.dumps({"dir": "a"}) + "\n")
    with pytest.raises(ValueError, match="split"):
        sim_folder(tmp_path)


def test_sim_folder_keeps_other_split_names(tmp_path: Path) -> None:
    sample = {"dir": "val/000001", "split": "val", "style": "curly", "world_seed": 7}
    (tmp_path / "index.jsonl").write_text(json.dumps(sample) + "\n")
    data = sim_folder(tmp_path)
    assert len(data.split("val")) == 1 and len(data.split(TRAIN)) == 0
    assert data.meta(0)["world_seed"] == "7" and data.files[0].rgb == tmp_path / "val/000001/rgb.png"


def fake_figaro(root: Path) -> None:
    rgb = np.zeros((30, 40, 3), np.uint8)
    rgb[..., 0] = 200
    gt = np.zeros((30, 40), np.uint8)
    gt[5:15, 10:30] = 255
    for folder, frames in (("Training", (1, 160, 1050)), ("Testing", (455,))):
        for frame in frames:
            write_rgb(root / "Original" / folder / f"Frame{frame:05d}-org.jpg", rgb)
            write_gray(root / "GT" / folder / f"Frame{frame:05d}-gt.pbm", gt)
    # The archive's junk: a duplicate, macOS metadata, an image without ground truth.
    write_gray(root / "GT" / "Training" / "Frame00001-gt(1).pbm", np.zeros((30, 40), np.uint8))
    (root / "GT" / "Training" / ".DS_Store").write_bytes(b"\0\1")
    write_gray(root / "__MACOSX" / "GT" / "Training" / "._Frame00001-gt.pbm", gt)
    write_rgb(root / "Original" / "Training" / "Frame00002-org.jpg", rgb)


def test_figaro_pairs_by_frame_and_skips_the_junk(tmp_path: Path) -> None:
    fake_figaro(tmp_path / "Figaro1k")
    data = figaro1k(tmp_path / "Figaro1k")
    assert [m["frame"] for m in (data.meta(i) for i in range(len(data)))] == ["1", "160", "1050", "455"]
    assert [data.meta(i)["style"] for i in range(len(data))] == ["straight", "wavy", "short", "kinky"]
    assert [data.meta(i)["split"] for i in range(len(data))] == [TRAIN, TRAIN, TRAIN, TEST]
    sample = data[0]
    assert sample.mask.sum() == 10 * 20 and sample.mask[10, 20] and not sample.mask[0, 0]
    assert sample.rgb.shape == (30, 40, 3)


def test_figaro_style_boundaries() -> None:
    assert [figaro_style(f) for f in (150, 151, 300, 301, 600, 601, 900, 901)] == [
        "straight", "wavy", "wavy", "curly", "kinky", "braids", "dreadlocks", "short"]
    with pytest.raises(ValueError):
        figaro_style(1051)


def test_figaro_wrong_folder_says_what_it_expects(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="Original"):
        figaro1k(tmp_path)


def test_celebamask_masks_resized_split_and_missing_hair(tmp_path: Path) -> None:
    root = tmp_path / "CelebAMask-HQ"
    rgb = np.full((64, 64, 3), 90, np.uint8)
    hair = np.zeros((32, 32), np.uint8)
    hair[:8, :] = 255  # top quarter
    for k in (3, 4001, 27001):
        write_rgb(root / "CelebA-HQ-img" / f"{k}.jpg", rgb)
    write_gray(root / "CelebAMask-HQ-mask-anno" / "0" / "00003_hair.png", hair)
    write_gray(root / "CelebAMask-HQ-mask-anno" / "13" / "27001_hair.png", hair)
    # 4001 has no hair file (its folder would be 2): no visible hair.
    data = celebamask_hq(root)
    assert [data.meta(i)["id"] for i in range(3)] == ["3", "4001", "27001"]
    assert [data.meta(i)["split"] for i in range(3)] == [TRAIN, TRAIN, TEST]
    first = data[0]
    assert first.mask.shape == (64, 64) and first.mask[:16].all() and not first.mask[16:].any()
    assert not data[1].mask.any()
