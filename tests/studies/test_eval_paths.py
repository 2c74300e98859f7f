"""`hairbot eval-paths` end to end on a tiny set: real renders, real files, consistent contents."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from services.planner.frame_planner import METHODS
from studies.path_report import COLUMNS_MD

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> tuple[Path, str]:
    out = tmp_path_factory.mktemp("eval_paths")
    done = subprocess.run(
        [sys.executable, "-m", "tools.cli", "eval-paths", "--styles-per-length", "1", "--views", "left",
         "--starts", "2", "--seed", "3", "--out", str(out)],
        check=False, cwd=ROOT, capture_output=True, text=True, timeout=240,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    return out, done.stdout


def _weighted(frames: list[dict], method: str, key: str) -> float:
    rows = [(f["methods"][method][key], f["methods"][method]["strokes"]) for f in frames]
    rows = [(v, n) for v, n in rows if v is not None and n]
    return sum(v * n for v, n in rows) / sum(n for _, n in rows)


def test_json_totals_agree_with_its_frames(study) -> None:
    out, _ = study
    report = json.loads((out / "paths.json").read_text())
    cfg, frames = report["config"], report["frames"]
    assert (cfg["styles_per_length"], cfg["views"], cfg["starts"], cfg["seed"]) == (1, ["left"], 2, 3)
    assert len(frames) == 3 and {f["length"] for f in frames} == {"short", "medium", "long"}
    assert all(f["view"] == "left" and f["hair_px"] > 0 and f["half_width_px"] > 0 for f in frames)
    for m in METHODS:
        s = report["summary"][m]
        mine = [f["methods"][m] for f in frames]
        assert s["frames"] == 3 and s["starts"] == sum(f["starts"] for f in mine) == 6
        assert s["failed_share"] == pytest.approx(sum(f["failed"] for f in mine) / 6)
        assert all(f["strokes"] + f["failed"] == f["starts"] for f in mine)
        assert s["coverage"] == pytest.approx(np.mean([f["coverage"] for f in mine]))
        assert 0.0 <= s["coverage"] <= 1.0
        if s["flow_alignment"] is not None:  # None only if every start failed
            assert 0.0 <= s["flow_alignment"] <= 1.0 and 0.0 < s["straightness"] <= 1.0 + 1e-9
            assert s["flow_alignment"] == pytest.approx(_weighted(frames, m, "flow_alignment_mean"))
            assert s["length_px"] == pytest.approx(_weighted(frames, m, "length_px_mean"))
        for f in mine:  # every planned stroke has a stop reason, every failed start a failure reason
            assert sum(f["stop_reasons"].values()) == f["strokes"]
            assert sum(f["failure_reasons"].values()) == f["failed"]
        assert sum(s["stop_reasons"].values()) + sum(s["failure_reasons"].values()) == s["starts"]
        per_length = [report["by_length"][length][m] for length in ("short", "medium", "long")]
        assert sum(p["starts"] for p in per_length) == s["starts"]
    assert set(report["summary"]["mesh"]["stop_reasons"]) <= {"reached_bottom", "face"}
    assert all(f["mesh_pieces"] >= 1 for f in frames) and report["mesh_pieces_median"] >= 1
    assert 0.0 <= report["flow_error_deg_median"] <= 90.0
    for v in report["paper_comparison"]:
        image, mesh = v["image"], v["mesh"]
        if v["verdict"] in ("agrees", "disagrees"):
            assert (v["verdict"] == "agrees") == ((image > mesh) == v["higher_is_better"])


def test_markdown_and_stdout_show_the_json_numbers(study) -> None:
    out, stdout = study
    report = json.loads((out / "paths.json").read_text())
    md = (out / "paths.md").read_text()
    assert "--styles-per-length 1 --views left --starts 2 --seed 3" in md
    assert "1.53" in md and "0.99" in md and "0.89" in md and "0.32" in md
    for m in METHODS:
        s = report["summary"][m]
        row = next(line for line in md.splitlines() if line.startswith(f"| {m} |"))
        cells = [c.strip() for c in row.strip("|").split("|")]
        expected = [m, str(s["frames"]), str(s["starts"])]
        expected += ["n/a" if s[k] is None else fmt.format(s[k]) for k, _, fmt, _ in COLUMNS_MD]
        assert cells == expected
        assert row in stdout
    agree = sum(v["verdict"] == "agrees" for v in report["paper_comparison"])
    assert f"agrees with the paper's on {agree} of {len(report['paper_comparison'])} stand-ins" in md


def test_figure_is_a_small_png_of_the_example_frames(study) -> None:
    out, _ = study
    path = out / "paths.png"
    assert path.stat().st_size < 400_000
    image = cv2.imread(str(path))
    assert image is not None and image.shape[1] == 3 * 240  # three example frames side by side
    # Red (mesh) and orange (image-based) path pixels are drawn over the hair.
    b, g, r = (image[..., i].astype(int) for i in range(3))
    assert np.sum((r > 200) & (g < 60) & (b < 60)) > 50
    assert np.sum((r > 230) & (g > 110) & (g < 170) & (b < 40)) > 50


def _face_run(tmp_path: Path, *extra: str) -> dict:
    done = subprocess.run(
        [sys.executable, "-m", "tools.cli", "eval-paths", "--styles-per-length", "1", "--views", "front",
         "--starts", "6", "--seed", "3", "--mask-face", *extra, "--out", str(tmp_path)],
        check=False, cwd=ROOT, capture_output=True, text=True, timeout=240,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "on the true face (" in done.stdout
    return json.loads((tmp_path / "paths.json").read_text())["summary"]


def test_with_the_face_region_no_stroke_reaches_the_true_face_even_if_the_mask_takes_it_for_hair(tmp_path) -> None:
    guarded, unguarded = _face_run(tmp_path / "face"), _face_run(tmp_path / "no_face", "--no-face")
    for m in METHODS:
        assert guarded[m]["strokes_on_face"] == 0 and guarded[m]["points_on_face"] == 0, m
        assert guarded[m]["strokes"] > 0, f"{m}: strokes are still planned on the hair"
    assert sum(unguarded[m]["strokes_on_face"] for m in METHODS) > 10, "the premise: without it, strokes cross the face"
    assert "start_on_face" in guarded["image"]["failure_reasons"], "starts drawn on the face are refused"
