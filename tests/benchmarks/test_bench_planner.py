"""`hairbot bench planner` runs and reports what it promises."""

from __future__ import annotations

from benchmarks.cli import format_table
from benchmarks.planner import bench_planner


def test_bench_planner_reports_every_step() -> None:
    result = bench_planner(repeats=2, n_starts=5)
    rows = {row["step"]: row for row in result["rows"]}
    for name in ("orientation_field", "shock_filter", "shock_filter_reference", "structure_tensor",
                 "flow_field", "path_image", "path_straight", "mesh_build", "path_mesh"):  # fmt: skip
        assert rows[name]["median_ms"] > 0.0, name
    assert rows["path_image"]["failed_starts"] == 0
    assert result["ratios"]["shock_filter_reference / shock_filter"] > 0.0
    assert set(result["meets_targets"]) == {"orientation_field", "path_image"}
    assert "orientation_field" in format_table(result)
