import numpy as np
import pytest

from sim_world.kinect_noise import (
    BASELINE_M,
    axial_sigma_m,
    kinect_depth_mm,
    projector_shadow,
    quantise_m,
)


def test_noise_grows_with_distance():
    z = np.array([0.5, 0.8, 1.5, 3.0], np.float32)
    s = axial_sigma_m(z)
    assert (np.diff(s) > 0).all() and s[1] == pytest.approx(0.0015, abs=2e-4)


def test_quantisation_steps_grow_as_depth_squared():
    z = np.linspace(0.79, 0.81, 4000, dtype=np.float32)
    step_near = np.diff(np.unique(quantise_m(z))).mean()
    z2 = np.linspace(1.58, 1.62, 4000, dtype=np.float32)
    step_far = np.diff(np.unique(quantise_m(z2))).mean()
    assert 0.0012 < step_near < 0.0025
    assert step_far / step_near == pytest.approx(4.0, rel=0.15)


def test_projector_shadow_falls_left_of_a_near_object():
    z = np.full((10, 200), 2.0, np.float32)
    z[:, 100:150] = 1.0
    shadow = projector_shadow(z, 525.0)
    width = 525.0 * BASELINE_M * (1 / 1.0 - 1 / 2.0)
    cols = np.nonzero(shadow[5])[0]
    assert cols.max() < 100 and len(cols) == pytest.approx(width, abs=2)
    assert not shadow[:, 100:].any()


def test_the_shadows_reach_from_the_depth_range_is_exact():
    # The reach taken from the image's own depths finds what a reach longer than any shadow finds.
    rng = np.random.default_rng(3)
    for _ in range(20):
        z = np.full((40, 640), rng.uniform(1.0, 10.0), np.float32)
        for _ in range(4):  # near boxes at random depths
            y0, x0 = rng.integers(0, 30), rng.integers(0, 600)
            z[y0 : y0 + 10, x0 : x0 + int(rng.integers(3, 40))] = rng.uniform(0.4, 1.5)
        z += rng.uniform(0, 0.01, z.shape).astype(np.float32)
        np.testing.assert_array_equal(projector_shadow(z, 525.0), projector_shadow(z, 525.0, reach_px=640))


def test_dropout_makes_holes_and_clean_regions_stay_close():
    rng = np.random.default_rng(0)
    z = np.full((120, 160), 0.9, np.float32)
    drop = np.zeros_like(z)
    drop[:, :80] = 0.5
    d = kinect_depth_mm(
        z, drop, 525.0, rng.standard_normal(z.shape, dtype=np.float32), rng.random(z.shape, dtype=np.float32)
    )
    assert 0.35 < (d[:, 10:70] == 0).mean() < 0.65 and (d[:, 90:150] == 0).mean() < 0.01
    assert np.abs(d[:, 90:150].astype(float) - 900).max() < 12


def test_out_of_range_depth_is_missing():
    z = np.array([[0.3, 5.0, 1.0]], np.float32).repeat(8, 0).repeat(8, 1)
    d = kinect_depth_mm(z, np.zeros_like(z), 525.0, np.zeros_like(z), np.ones_like(z))
    assert (d[:, 2:6] == 0).all() and (d[:, 10:14] == 0).all() and (d[:, 18:22] > 0).all()


def test_raw_disparity_round_trip_and_known_points():
    # The raw code model lives with the Kinect driver; the sim's dumps (fakenect) use it too.
    from services.camera_kinect.kinect_depth import NO_READING as RAW_NONE
    from services.camera_kinect.kinect_depth import mm_to_raw11 as raw_from_mm
    from services.camera_kinect.kinect_depth import raw11_to_mm as mm_from_raw

    mm = np.array([0, 600, 800, 1500, 3000], np.uint16)
    raw = raw_from_mm(mm)
    assert raw[0] == RAW_NONE and (np.diff(raw[1:].astype(int)) > 0).all()  # farther is more disparity
    back = mm_from_raw(raw)
    assert back[0] == 0 and np.allclose(back[1:], mm[1:], rtol=0.01)
    assert 500 < raw[2] < 900  # ~0.8 m is raw ~ 675 on a stock Kinect
