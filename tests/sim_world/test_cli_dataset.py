import json

import cv2
import numpy as np
import pytest

from benchmarks.sim_stream import bench_render
from sim_world.dataset import generate_dataset, parse_splits
from sim_world.frame_io import read_frame
from tools.cli import main


def test_sim_render_writes_the_frame_files(tmp_path):
    out = tmp_path / "frame"
    code = main(
        [
            "sim",
            "render",
            "--style",
            "short-wavy",
            "--color",
            "auburn",
            "--view",
            "right",
            "--seed",
            "3",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    depth = cv2.imread(str(out / "depth.png"), cv2.IMREAD_UNCHANGED)
    assert depth.dtype == np.uint16 and depth.shape == (480, 640) and 500 < np.median(depth[depth > 0]) < 4000
    cam = json.loads((out / "camera.json").read_text())
    assert cam["width"] == 640 and cam["height"] == 480 and cam["depth_scale"] == 0.001
    assert np.array(cam["K"]).shape == (3, 3) and np.array(cam["T_base_cam"]).shape == (4, 4)
    frame = read_frame(out)
    assert frame.view == "right" and frame.hair_mask.any()
    assert np.array_equal(np.isnan(frame.orientation), ~frame.hair_mask)


def test_bad_style_on_the_command_line_names_the_choices(tmp_path):
    with pytest.raises(ValueError, match="straight"):
        main(["sim", "render", "--style", "long-spiky", "--out", str(tmp_path)])


def test_dataset_layout_and_determinism(tmp_path):
    a = generate_dataset(tmp_path / "a", 2, seed=4, density=0.15)
    b = generate_dataset(tmp_path / "b", 1, seed=4, density=0.15)  # a smaller set starts the same
    rows = [json.loads(line) for line in a.read_text().splitlines()]
    assert len(rows) == 2 and rows[:1] == [json.loads(line) for line in b.read_text().splitlines()]
    assert rows[0] != rows[1]
    for row in rows:
        folder = tmp_path / "a" / row["dir"]
        assert {"rgb.png", "depth.png", "mask.png", "orientation.npy", "camera.json"} <= {
            p.name for p in folder.iterdir()
        }
        assert row["split"] in ("train", "val", "test") and row["view"] in ("left", "front", "right")
    meta = json.loads((tmp_path / "a" / "dataset.json").read_text())
    assert meta["count"] == 2 and meta["layout_version"] == 1
    first = cv2.imread(str(tmp_path / "a" / rows[0]["dir"] / "rgb.png"))
    again = cv2.imread(str(tmp_path / "b" / rows[0]["dir"] / "rgb.png"))
    assert np.array_equal(first, again)


def test_split_parsing():
    assert parse_splits("train=8,test=2") == {"train": 0.8, "test": 0.2}
    with pytest.raises(ValueError):
        parse_splits("train")


def test_bench_reports_frames_per_second():
    result = bench_render(0.5, style="short-straight")
    assert result["frames"] >= 1 and result["fps"] > 0 and result["first_frame_s"] > 0
