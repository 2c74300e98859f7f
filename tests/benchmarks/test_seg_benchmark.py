"""`hairbot bench segmenter` returns the rows `benchmarks.cli.format_table` prints."""

from __future__ import annotations

import argparse

import pytest

from benchmarks import segmenter as benchmark
from benchmarks.segmenter import bench_segmenter, synthetic_scene


def test_rows_for_every_size_thread_count_and_the_whole_frame(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(benchmark, "INPUT_SIZES", ((64, 48), (96, 72)))  # fewer, smaller: a quick test
    result = bench_segmenter(argparse.Namespace(seconds=0.01))
    names = [row["what"] for row in result["rows"]]
    assert names[:4] == ["network 64x48"] * 2 + ["network 96x72"] * 2
    assert [row["threads"] for row in result["rows"][:4]] == [2, 1, 2, 1]
    # + the refinement, the frame at 2 and 1 threads, and the frame with the shipped outline refiner
    assert len(names) == 4 + 1 + 2 + 1
    assert sum(name.startswith("frame 640x480") for name in names) == 3
    assert names[-1].endswith("outline refiner")
    for row in result["rows"]:
        assert row["frames"] >= 1 and row["p50_ms"] <= row["p95_ms"] and row["frames_per_s"] > 0
    assert result["notes"]


def test_synthetic_scene_is_a_head_in_front_of_a_wall() -> None:
    rgb, depth, probability = synthetic_scene()
    assert rgb.shape == (480, 640, 3) and depth.shape == (480, 640) and probability.shape == (480, 640)
    hair = probability > 0.5
    assert depth[hair].max() <= 800 < depth[~hair].max()
