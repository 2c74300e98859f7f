"""Robust hair-plane fit in the camera frame, and back-projection through K."""

from __future__ import annotations

import numpy as np
import pytest

from common.hair_plane import fit_hair_plane, hair_points


def angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(abs(a @ b) / np.linalg.norm(a) / np.linalg.norm(b), -1, 1))))


def test_backprojection_through_the_intrinsics() -> None:
    K = np.array([[500.0, 0, 320], [0, 500.0, 240], [0, 0, 1]])
    mask = np.zeros((480, 640), bool)
    depth = np.zeros((480, 640), np.uint16)
    mask[140, 420] = mask[10, 10] = True
    depth[140, 420] = 1000  # the other masked pixel has no depth: skipped
    points = hair_points(mask, depth, K, 0.001)
    assert points.shape == (1, 3)
    assert np.allclose(points[0], [100 * 1.0 / 500, -100 * 1.0 / 500, 1.0])


def test_backprojection_subsamples_in_row_order() -> None:
    rng = np.random.default_rng(1)
    K = np.array([[525.0, 0, 319.5], [0, 525.0, 239.5], [0, 0, 1]])
    mask = rng.random((480, 640)) < 0.3
    depth = rng.integers(0, 1500, (480, 640)).astype(np.uint16)  # ~0.07 % without depth
    rows, cols = np.nonzero(mask & (depth > 0))
    step = rows.size // 5000
    points = hair_points(mask, depth, K, 0.001, max_points=5000)
    z = depth[rows[::step], cols[::step]] * 0.001
    assert np.allclose(points, np.column_stack([(cols[::step] - 319.5) * z / 525, (rows[::step] - 239.5) * z / 525, z]))
    assert hair_points(np.zeros((480, 640), bool), depth, K, 0.001).shape == (0, 3)


def test_tilted_plane_with_outliers() -> None:
    rng = np.random.default_rng(0)
    xy = rng.uniform(-0.15, 0.15, (3000, 2))
    z = 0.8 + 0.3 * xy[:, 0] - 0.2 * xy[:, 1] + rng.normal(0, 0.002, 3000)
    points = np.column_stack([xy, z])
    outliers = rng.uniform([-0.15, -0.15, 0.5], [0.15, 0.15, 2.5], (1000, 3))  # 25%
    plane = fit_hair_plane(np.vstack([points, outliers]))
    true_normal = np.array([0.3, -0.2, -1.0])
    assert angle_deg(plane.normal, true_normal) < 1.0
    assert plane.normal @ plane.point < 0, "normal must face the camera at the origin"
    assert np.linalg.norm(plane.normal) == pytest.approx(1.0)
    # The point lies on the true plane.
    assert plane.point[2] == pytest.approx(0.8 + 0.3 * plane.point[0] - 0.2 * plane.point[1], abs=0.003)
    assert plane.rms_m < 0.004


def test_curved_hair_gives_the_average_plane() -> None:
    # The back of a head (sphere, radius 0.1 m, centre 0.9 m ahead), seen by the camera: the
    # visible cap faces the camera, so the plane's normal points back along the optical axis.
    rng = np.random.default_rng(1)
    directions = rng.normal(size=(4000, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    cap = directions[directions[:, 2] < -0.5]
    points = np.array([0.05, -0.02, 0.9]) + 0.1 * cap
    plane = fit_hair_plane(points)
    assert angle_deg(plane.normal, np.array([0, 0, -1.0])) < 3.0
    assert plane.normal[2] < 0


def test_normal_is_flipped_toward_the_camera_whatever_the_point_order() -> None:
    rng = np.random.default_rng(2)
    xy = rng.uniform(-0.1, 0.1, (200, 2))
    points = np.column_stack([xy, np.full(200, 0.7)])
    for order in (points, points[::-1]):
        assert np.allclose(fit_hair_plane(order).normal, [0, 0, -1], atol=1e-6)


def test_too_few_points_give_no_plane() -> None:
    assert fit_hair_plane(np.zeros((5, 3))) is None
