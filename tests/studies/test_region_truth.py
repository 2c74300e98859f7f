"""The can-start region's probes against clicks at their starts on later frames (studies/region_truth.py)."""

from __future__ import annotations

from studies.region_truth import study


def test_clicks_at_the_yes_starts_are_planned_on_later_frames_both_ways():
    result = study(("right",), 2.0, (3.0,), 40)["right"]
    assert 0 < result["yes"] <= result["probes"] and result["clicks"] == result["yes"]
    assert result["clicks_ok"] + sum(result["click_failures"].values()) == result["clicks"]
    assert max(result["clicks_ok"], result["the_probe_path_later_ok"]) <= result["either_ok"] <= result["clicks"]
    assert all("newer_path_on_probe_frame" in r for r in result["failed"])
    # Where it was written: the probe's own path passed on the later frame at least as often.
    assert result["the_probe_path_later_ok"] >= result["clicks_ok"]
