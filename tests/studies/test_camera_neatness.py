"""studies.camera_neatness: the rank correlation, and the cells under a comb's swath as a camera sees it."""

from __future__ import annotations

import numpy as np
import pytest

from sim_world.camera import Camera
from studies.camera_neatness import covered_cells, spearman


def test_rank_correlation_of_orders():
    assert spearman([1, 2, 3, 4], [10, 20, 30, 40]) == pytest.approx(1.0)
    assert spearman([1, 2, 3, 4], [4, 3, 2, 1]) == pytest.approx(-1.0)


class _OneCamera:
    def __init__(self, camera: Camera):
        self._camera = camera

    def camera(self, view: str) -> Camera:
        return self._camera


def test_a_swath_covers_the_cells_along_its_path():
    K = np.array([[525.0, 0, 320], [0, 525.0, 240], [0, 0, 1]])
    camera = Camera(K, np.eye(4))  # looking along +z of the base frame
    poses = np.tile(np.eye(4), (50, 1, 1))
    poses[:, 0, 3] = np.linspace(-0.1, 0.1, 50)  # a 20 cm stroke across the image, 0.7 m away
    poses[:, 2, 3] = 0.7
    cells = covered_cells(_OneCamera(camera), "left", [poses], (20, 26), 24, width_m=0.05)
    rows = np.nonzero(cells.any(axis=1))[0]
    assert set(rows) <= {9, 10} and cells[rows].sum() >= 6  # a band of cells across the middle row
