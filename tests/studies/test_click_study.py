"""The click study's pure parts: where clicks land and how outcomes are counted."""

from __future__ import annotations

import numpy as np

from studies.click_study import EDGE_MARGIN_PX, ClickOutcome, sample_clicks, summarise


def test_clicks_land_on_the_mask_away_from_its_edge_and_never_twice():
    mask = np.zeros((480, 640), bool)
    mask[100:200, 300:340] = True
    clicks = sample_clicks(mask, 50, np.random.default_rng(1))
    x, y = clicks[:, 0].astype(int), clicks[:, 1].astype(int)
    assert np.all((x >= 300 + EDGE_MARGIN_PX) & (x < 340 - EDGE_MARGIN_PX))
    assert np.all((y >= 100 + EDGE_MARGIN_PX) & (y < 200 - EDGE_MARGIN_PX))
    assert len({(a, b) for a, b in zip(x, y)}) == 50


def test_the_ok_rate_counts_only_clicks_that_gave_a_path():
    def outcome(view, outcome, ms=10.0):
        return ClickOutcome("short-straight", view, "image", (1.0, 2.0), outcome, ms, 20, 0.05)

    outcomes = [outcome("left", "ok"), outcome("left", "ik:position_error", 30.0), outcome("left", "path:no_step_stalled", 0.0),
                outcome("front", "ok", 20.0), outcome("front", "check:head_keep_out", 40.0)]
    summary = summarise(outcomes)
    assert summary["left"]["paths"] == 2 and summary["left"]["ok"] == 1 and summary["left"]["ok_rate"] == 0.5
    assert summary["left"]["reasons"] == {"ik:position_error": 1, "path:no_step_stalled": 1}
    assert summary["all"]["ok"] == 2 and summary["all"]["paths"] == 4
    assert summary["short-straight"]["paths"] == 4
    assert summary["all"]["plan_ms_median"] == 25.0 and summary["all"]["plan_ms_median_ok"] == 15.0
