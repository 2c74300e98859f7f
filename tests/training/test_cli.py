"""`hairbot segment` and `hairbot train-segmenter`, called as the CLI calls them."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from services.segmenter.model import HairSegNet, ModelConfig, load_weights, save_weights
from training import cli

K = [[500.0, 0.0, 159.5], [0.0, 500.0, 119.5], [0.0, 0.0, 1.0]]


def run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="hairbot")
    cli.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(argv)
    return args.func(args)


@pytest.fixture
def images(tmp_path: Path) -> dict[str, Path]:
    rgb = np.zeros((240, 320, 3), np.uint8)
    rgb[60:180, 80:240] = (150, 90, 50)
    depth = np.full((240, 320), 800, np.uint16)
    paths = {"rgb": tmp_path / "rgb.png", "depth": tmp_path / "depth.png", "camera": tmp_path / "camera.json"}
    cv2.imwrite(str(paths["rgb"]), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    cv2.imwrite(str(paths["depth"]), depth)
    paths["camera"].write_text(json.dumps({"K": K, "depth_scale": 0.001}))
    return paths


@pytest.fixture
def weights(tmp_path: Path) -> Path:
    model = HairSegNet(ModelConfig(input_width=64, input_height=48))
    torch.nn.init.constant_(model.head.bias, 8.0)  # every pixel hair: a plane must come out
    torch.nn.init.zeros_(model.head.weight)
    save_weights(model, tmp_path / "w.pt")
    return tmp_path / "w.pt"


def test_segment_writes_a_mask_and_prints_the_plane(images: dict[str, Path], weights: Path, tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out" / "mask.png"
    code = run(["segment", str(images["rgb"]), "--depth", str(images["depth"]), "--camera", str(images["camera"]),
                "--out", str(out), "--weights", str(weights), "--device", "cpu"])
    assert code == 0
    mask = cv2.imread(str(out), cv2.IMREAD_UNCHANGED)
    assert mask.shape == (240, 320) and mask.dtype == np.uint8 and set(np.unique(mask)) == {255}
    summary = json.loads(capsys.readouterr().out)
    assert summary["hair_pixels"] == 240 * 320
    assert summary["plane"]["normal"] == pytest.approx([0, 0, -1], abs=1e-3)
    assert summary["plane"]["point_m"][2] == pytest.approx(0.8, abs=1e-3)


def test_segment_without_weights_says_how_to_train(images: dict[str, Path], tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    code = run(["segment", str(images["rgb"]), "--out", str(tmp_path / "m.png"), "--weights", str(tmp_path / "no.pt")])
    assert code == 2
    assert "hairbot train-segmenter" in capsys.readouterr().err
    assert not (tmp_path / "m.png").exists()


def test_segment_refuses_an_eight_bit_depth(images: dict[str, Path], weights: Path, tmp_path: Path) -> None:
    cv2.imwrite(str(tmp_path / "d8.png"), np.zeros((240, 320), np.uint8))
    code = run(["segment", str(images["rgb"]), "--depth", str(tmp_path / "d8.png"), "--out", str(tmp_path / "m.png"),
                "--weights", str(weights)])
    assert code == 2


def test_train_then_resume_a_finished_run(sim_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    common = ["train-segmenter", "--sim-dir", str(sim_dir), "--out", str(tmp_path / "run"), "--device", "cpu"]
    assert run(common + ["--input-size", "64x48", "--epochs", "1", "--batch-size", "8", "--seed", "3"]) == 0
    assert load_weights(tmp_path / "run" / "best.pt", torch.device("cpu")).config.input_width == 64
    printed = capsys.readouterr().out
    assert "24 training and 8 held-out samples" in printed and "best held-out IoU" in printed
    # Resuming takes the checkpoint's settings: the run is complete, nothing more to train.
    assert run(common + ["--resume", str(tmp_path / "run" / "last.pt")]) == 0
    assert len(json.loads((tmp_path / "run" / "history.json").read_text())) == 1


def test_train_needs_the_held_out_split(sim_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run(["train-segmenter", "--sim-dir", str(sim_dir), "--out", str(tmp_path), "--held-out-split", "val"]) == 2
    assert "'val'" in capsys.readouterr().err


def test_train_needs_a_data_source(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run(["train-segmenter", "--out", str(tmp_path)]) == 2
    assert "--sim-dir" in capsys.readouterr().err


def test_input_size_must_be_w_x_h() -> None:
    with pytest.raises(SystemExit):
        run(["train-segmenter", "--out", "x", "--input-size", "224"])
