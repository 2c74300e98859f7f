"""`hairbot plan` end to end on files, and the frame planner's refusals."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from services.planner.frame_planner import DepthView, FramePlanner
from services.planner.plan_result import PlanError
from tests.services.planner.conftest import KINECT_K, sphere_depth
from tools import plan as cli


def run_cli(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="hairbot")
    cli.register(parser.add_subparsers())
    args = parser.parse_args(argv)
    return args.func(args)


@pytest.fixture(scope="module")
def frame_files(tmp_path_factory, wavy_hair) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("frame")
    depth_m = sphere_depth()
    ys = np.mgrid[0:480, 0:640][0]
    mask = (depth_m > 0) & (ys < 300)
    bgr = cv2.cvtColor(wavy_hair.grey, cv2.COLOR_GRAY2BGR)
    files = {"rgb": folder / "rgb.png", "mask": folder / "mask.png", "depth": folder / "depth.png"}
    cv2.imwrite(str(files["rgb"]), bgr)
    cv2.imwrite(str(files["mask"]), mask.astype(np.uint8) * 255)
    cv2.imwrite(str(files["depth"]), np.round(depth_m * 1000).astype(np.uint16))
    files["camera"] = folder / "camera.json"
    camera = {"K": KINECT_K.tolist(), "width": 640, "height": 480,
              "T_base_cam": np.eye(4).tolist(), "depth_scale": 0.001}  # fmt: skip
    files["camera"].write_text(json.dumps(camera))
    return files


def test_plan_image_method_writes_path_and_orientation(frame_files, tmp_path, wavy_hair) -> None:
    out, theta_out = tmp_path / "path.json", tmp_path / "theta.npy"
    code = run_cli(["plan", "--rgb", str(frame_files["rgb"]), "--mask", str(frame_files["mask"]),
                    "--start", "320,200", "--out", str(out), "--orientation-out", str(theta_out)])  # fmt: skip
    assert code == 0
    result = json.loads(out.read_text())
    points = np.array(result["points"])
    assert points[0].tolist() == [320.0, 200.0] and len(points) > 5
    assert result["method"] == "image" and result["stop_reason"] == "left_hair"
    assert points[-1, 1] > 250  # went down the hair
    theta = np.load(theta_out)
    assert theta.shape == (480, 640) and theta.dtype == np.float32
    assert 0.0 <= theta.min() and theta.max() < np.pi


def test_plan_mesh_method_uses_depth_and_camera(frame_files, tmp_path) -> None:
    out = tmp_path / "mesh.json"
    code = run_cli(["plan", "--rgb", str(frame_files["rgb"]), "--mask", str(frame_files["mask"]),
                    "--depth", str(frame_files["depth"]), "--camera", str(frame_files["camera"]),
                    "--start", "300,180", "--method", "mesh", "--out", str(out)])  # fmt: skip
    assert code == 0
    result = json.loads(out.read_text())
    assert result["stop_reason"] == "reached_bottom"
    assert len(result["points_3d"]) == len(result["points"]) > 5
    z_first, z_last = result["points_3d"][0][2], result["points_3d"][-1][2]
    assert 0.45 < z_first < 0.6 and 0.45 < z_last < 0.6  # metres: the sphere's near side


def test_bad_start_gives_a_reason_and_writes_nothing(frame_files, tmp_path, capsys) -> None:
    out, theta_out = tmp_path / "path.json", tmp_path / "theta.npy"
    code = run_cli(["plan", "--rgb", str(frame_files["rgb"]), "--mask", str(frame_files["mask"]),
                    "--start", "10,10", "--out", str(out), "--orientation-out", str(theta_out)])  # fmt: skip
    assert code == cli.EXIT_NO_PATH
    assert "start_outside_hair" in capsys.readouterr().err
    assert not out.exists() and not theta_out.exists()


def test_mesh_without_depth_and_unreadable_input_are_refused(frame_files, tmp_path, capsys) -> None:
    out = tmp_path / "path.json"
    base = ["plan", "--rgb", str(frame_files["rgb"]), "--start", "320,200", "--out", str(out)]
    assert run_cli([*base, "--mask", str(frame_files["mask"]), "--method", "mesh"]) == cli.EXIT_NO_PATH
    assert "no_depth" in capsys.readouterr().err
    assert run_cli([*base, "--mask", str(tmp_path / "missing.png")]) == cli.EXIT_BAD_INPUT
    assert "cannot read" in capsys.readouterr().err
    assert not out.exists()


def test_frame_planner_refusals_and_methods(wavy_hair) -> None:
    rgb = cv2.cvtColor(wavy_hair.grey, cv2.COLOR_GRAY2RGB)
    with pytest.raises(PlanError) as err:
        FramePlanner(rgb, np.zeros((480, 640), np.uint8)).plan((320.0, 200.0))
    assert err.value.reason == "no_hair"
    mask = np.zeros((480, 640), np.uint8)
    mask[40:440, 40:600] = 255
    planner = FramePlanner(rgb, mask, DepthView(depth_m=np.full((480, 640), 0.7, np.float32), k=KINECT_K))
    with pytest.raises(PlanError) as err:
        planner.plan((700.0, 10.0))
    assert err.value.reason == "start_outside_image"
    image = planner.plan((320.0, 60.0), method="image")
    straight = planner.plan((320.0, 60.0), method="straight")
    flipped = planner.plan((320.0, 400.0), method="image", flip=True)
    mesh = planner.plan((320.0, 60.0), method="mesh")
    assert straight.params["straightness"] > image.params["straightness"] == 0.0
    assert flipped.points[-1, 1] < 400.0 - 50
    assert mesh.points[-1, 1] > 390 and mesh.points_3d is not None
    with pytest.raises(ValueError, match="method"):
        planner.plan((320.0, 60.0), method="spline")


def test_a_start_with_no_step_is_refused_with_its_reason(wavy_hair) -> None:
    rgb = cv2.cvtColor(wavy_hair.grey, cv2.COLOR_GRAY2RGB)
    mask = np.zeros((480, 640), np.uint8)
    mask[100:103, 100:400] = 1  # a 3-row sliver: every step down leaves it at once
    with pytest.raises(PlanError) as err:
        FramePlanner(rgb, mask).plan((200.0, 101.0))
    assert err.value.reason in ("no_step_left_hair", "no_step_sharp_turn")


def test_mesh_start_in_the_bottom_band_is_refused(wavy_hair) -> None:
    rgb = cv2.cvtColor(wavy_hair.grey, cv2.COLOR_GRAY2RGB)
    mask = np.zeros((480, 640), np.uint8)
    mask[40:440, 40:600] = 1
    planner = FramePlanner(rgb, mask, DepthView(depth_m=np.full((480, 640), 0.7, np.float32), k=KINECT_K))
    with pytest.raises(PlanError) as err:
        planner.plan((320.0, 436.0), method="mesh")
    assert err.value.reason == "no_step_reached_bottom"
