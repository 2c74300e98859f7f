"""studies.placement: the hair share in cells the arm can comb from, per placement of the arm."""

from __future__ import annotations

import numpy as np
import pytest

from studies.placement import cell_coverage, table, view_reach


def test_coverage_is_the_share_of_usable_pixels_in_cells_whose_probe_passed():
    usable = np.zeros((40, 60), dtype=bool)
    usable[5:35, 5:55] = True  # 30 x 50 pixels over six 20 px cells
    starts = np.array([[10.0, 10.0], [30.0, 10.0], [50.0, 30.0]])  # cells (0, 0), (0, 1), (1, 2)
    passed = np.array([True, False, True])
    expected = (usable[0:20, 0:20].sum() + usable[20:40, 40:60].sum()) / usable.sum()
    assert cell_coverage(usable, starts, passed, 20) == pytest.approx(expected)
    assert cell_coverage(usable, starts, np.zeros(3, dtype=bool), 20) == 0.0
    assert cell_coverage(np.zeros((40, 60), dtype=bool), starts, passed, 20) == 0.0


def test_a_head_out_of_the_arms_reach_gets_no_stroke_and_the_default_gets_some():
    near = view_reach((0.0, 0.0, 0.0), "right", cell_px=60)
    far = view_reach((60.0, 0.0, 0.0), "right", cell_px=60)
    assert near.probed > 0 and far.probed > 0, "both views have hair to probe"
    assert near.ok > 0 and 0 < near.coverage <= 1
    assert far.ok == 0 and far.coverage == 0.0 and sum(far.refusals.values()) == far.probed
    text = table([{"offset_cm": [0.0, 0.0, 0.0], "mean_coverage": near.coverage, "views": {"right": near.__dict__}},
                  {"offset_cm": [60.0, 0.0, 0.0], "mean_coverage": 0.0, "views": {"right": far.__dict__}}])
    assert "<- the default" in text.splitlines()[1] and "head_x_m = 0.40" in text.splitlines()[-1]
