"""Where a path of pixels first meets a region: every step is looked at, not only the points."""

from __future__ import annotations

import numpy as np

from common.path_region import points_before


def test_a_path_is_kept_up_to_the_region_and_a_step_across_a_thin_one_is_caught():
    band = np.zeros((40, 40), bool)
    band[20, :] = True  # one pixel thick
    down = np.array([[5.0, y] for y in range(0, 40, 6)])  # steps of 6 px: no point lands on row 20
    assert not band[down[:, 1].astype(int), 5].any(), "the premise: only the steps cross it"
    kept = points_before(band, down)
    assert kept == 4 and down[kept - 1, 1] < 20 < down[kept, 1]
    assert points_before(band, np.array([[5.0, 0.0], [5.0, 20.0], [5.0, 30.0]])) == 1, "a point on it ends the path there"
    assert points_before(band, np.array([[5.0, 20.0], [5.0, 30.0]])) == 0
    assert points_before(band, np.array([[5.0, 0.0], [9.0, 10.0]])) == 2, "never reached: all of it"
    assert points_before(band, np.array([[-10.0, 20.0], [-5.0, 20.0]])) == 2, "outside the image is outside the region"
    assert points_before(band, np.zeros((0, 2))) == 0
