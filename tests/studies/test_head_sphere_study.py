"""The head-sphere study's fit on points whose sphere is known."""

from __future__ import annotations

import numpy as np

from studies.head_sphere_study import fit_sphere

CENTRE = np.array([0.4, 0.05, 0.55])


def cap(n: int, radius: float, rng: np.random.Generator) -> np.ndarray:
    """n points on the upper, camera-facing quarter of a sphere (what a camera sees of a head)."""
    d = rng.normal(size=(n, 3)) * [1.0, 1.0, 0.5] + [0.0, 1.0, 0.8]
    return CENTRE + radius * d / np.linalg.norm(d, axis=1, keepdims=True)


def test_the_fit_finds_a_partly_seen_sphere_with_outliers_from_a_wrong_start():
    rng = np.random.default_rng(0)
    points = np.vstack([cap(1500, 0.12, rng), CENTRE + rng.uniform(-0.3, 0.3, (100, 3))])
    start = CENTRE + [0.03, -0.02, 0.02]
    centre, radius = fit_sphere(points, start, None)
    assert np.linalg.norm(centre - CENTRE) < 1e-3 and abs(radius - 0.12) < 1e-3
    held, _ = fit_sphere(points, start, 0.12)
    assert np.linalg.norm(held - CENTRE) < 1e-3


def test_a_wrong_held_radius_moves_the_centre_along_the_view():
    points = cap(1500, 0.12, np.random.default_rng(1))
    centre, _ = fit_sphere(points, CENTRE, 0.14)
    assert np.linalg.norm(centre - CENTRE) > 0.01, "the bias the study measures on real hair layers"
