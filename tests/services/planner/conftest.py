"""Shared fixtures: synthetic hair with exact orientation, analytic flow fields, a sphere's depth."""

from __future__ import annotations

import numpy as np
import pytest

from services.planner.path_integrator import FlowField
from services.planner.structure_tensor import OrientationField
from studies.synthetic_hair import SyntheticHair, ThetaFn, draw_hair, swirl_field, wavy_field

KINECT_K = np.array([[525.0, 0.0, 319.5], [0.0, 525.0, 239.5], [0.0, 0.0, 1.0]])


@pytest.fixture(scope="session")
def wavy_hair() -> SyntheticHair:
    return draw_hair(wavy_field(), seed=1)


@pytest.fixture(scope="session")
def swirl_hair() -> SyntheticHair:
    return draw_hair(swirl_field(320.0, 240.0), seed=2)


def exact_flow(theta_fn: ThetaFn, mask: np.ndarray, coherence: float = 1.0) -> FlowField:
    """The flow field of an analytic orientation, with the given coherence everywhere."""
    h, w = mask.shape
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float64)
    theta = np.mod(theta_fn(xs, ys), np.pi).astype(np.float32)
    field = OrientationField(theta=theta, coherence=np.full((h, w), coherence, np.float32))
    return FlowField.from_orientation(field, mask)


def sphere_depth(
    radius: float = 0.12, distance: float = 0.6, shape: tuple[int, int] = (480, 640)
) -> np.ndarray:
    """Depth (m) of a sphere on the optical axis of a KINECT_K camera; 0 where the ray misses."""
    h, w = shape
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float64)
    rx, ry = (xs - KINECT_K[0, 2]) / KINECT_K[0, 0], (ys - KINECT_K[1, 2]) / KINECT_K[1, 1]
    a = rx * rx + ry * ry + 1.0
    disc = distance**2 - a * (distance**2 - radius**2)
    return np.where(disc > 0, (distance - np.sqrt(np.maximum(disc, 0.0))) / a, 0.0)
