"""lookup_depth: the median of the valid depths in the smallest window around each pixel that has one."""

from __future__ import annotations

import numpy as np
import pytest

from services.trajectory.depth_lookup import MissingDepthError, lookup_depth


def _one_by_one(depth_mm, pixels, first=1, largest=8):
    """The definition, pixel by pixel: windows clipped by the image's edge, growing over holes."""
    z, filled = np.full(len(pixels), np.nan), np.zeros(len(pixels), bool)
    for i, (x, y) in enumerate(pixels):
        c = int(np.clip(np.rint(x), 0, depth_mm.shape[1] - 1))
        r = int(np.clip(np.rint(y), 0, depth_mm.shape[0] - 1))
        for radius in range(first, largest + 1):
            patch = depth_mm[max(r - radius, 0): r + radius + 1, max(c - radius, 0): c + radius + 1]
            if (patch > 0).any():
                z[i], filled[i] = np.median(patch[patch > 0]) / 1000.0, radius > first
                break
    return z, filled


def test_the_same_depths_as_pixel_by_pixel_at_edges_and_over_holes():
    rng = np.random.default_rng(0)
    grown = []
    for _ in range(50):
        depth = rng.integers(600, 1400, (48, 64)).astype(np.uint16)
        depth[rng.random(depth.shape) < rng.uniform(0.0, 0.8)] = 0
        pixels = np.column_stack([rng.uniform(-2, 66, 200), rng.uniform(-2, 50, 200)])  # some off the image
        want = _one_by_one(depth, pixels)
        if np.isnan(want[0]).any():
            with pytest.raises(MissingDepthError) as err:
                lookup_depth(depth, pixels)
            np.testing.assert_array_equal(err.value.indices, np.flatnonzero(np.isnan(want[0])))
        else:
            got = lookup_depth(depth, pixels)
            np.testing.assert_array_equal(got[0], want[0])
            np.testing.assert_array_equal(got[1], want[1])
            grown.append(want[1].mean())
    assert 0 < np.mean(grown) < 0.5, "the cases cover both the first window and grown ones"


def test_a_hole_wider_than_the_search_is_an_error_naming_the_points():
    depth = np.full((40, 40), 900, np.uint16)
    depth[5:35, 5:35] = 0
    with pytest.raises(MissingDepthError) as err:
        lookup_depth(depth, np.array([[2.0, 2.0], [20.0, 20.0]]))
    assert err.value.indices.tolist() == [1]
