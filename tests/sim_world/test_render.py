import time

import numpy as np
import pytest

from common.geometry import invert_pose
from sim_world.style import HairStyle
from sim_world.world import World
from studies.sim_structure_tensor import angle_difference, structure_tensor_orientation


def _back_project(frame, depth_mm, ys, xs):
    z = depth_mm[ys, xs] / 1000.0
    K = frame.K
    cam = np.stack([(xs - K[0, 2]) * z / K[0, 0], (ys - K[1, 2]) * z / K[1, 1], z], -1)
    return cam @ frame.T_base_cam[:3, :3].T + frame.T_base_cam[:3, 3]


def test_frame_has_the_kinect_shape_and_types(still_world):
    f = still_world.render("left")
    assert f.rgb.shape == (480, 640, 3) and f.rgb.dtype == np.uint8
    assert f.depth_mm.dtype == np.uint16 and f.depth_clean_mm.shape == (480, 640)
    assert f.hair_mask.dtype == bool and 0.03 < f.hair_mask.mean() < 0.4
    on = f.orientation[f.hair_mask]
    assert np.isfinite(on).all() and on.min() >= 0.0 and on.max() < np.pi
    assert np.isnan(f.orientation[~f.hair_mask]).all()
    assert f.orientation_confidence.max() <= 1.0 and (f.orientation_confidence[~f.hair_mask] == 0).all()
    assert np.allclose(f.K[[0, 1], [0, 1]], 525.0)


def test_same_seed_same_image_other_seed_other_image():
    style = HairStyle.parse("short-straight", color="blond", density=0.3)
    a = World(style, seed=5).render("front", 0.4)
    b = World(style, seed=5).render("front", 0.4)
    c = World(style, seed=6).render("front", 0.4)
    assert np.array_equal(a.rgb, b.rgb) and np.array_equal(a.depth_mm, b.depth_mm)
    assert np.array_equal(a.hair_mask, b.hair_mask)
    assert np.abs(a.rgb.astype(int) - c.rgb.astype(int)).mean() > 2.0


def test_clean_depth_lies_on_the_head_and_on_the_strands(still_world):
    f = still_world.render("left")
    T_head_base = invert_pose(still_world.head_pose(0.0))
    person = f.depth_clean_mm < 1200
    rng = np.random.default_rng(0)
    skin = np.argwhere(person & ~f.hair_mask)
    ys, xs = skin[rng.choice(len(skin), 300, replace=False)].T
    p = _back_project(f, f.depth_clean_mm, ys, xs) @ T_head_base[:3, :3].T + T_head_base[:3, 3]
    assert np.median(np.abs(still_world.head.sdf(p))) < 0.001  # 1 mm depth quantisation
    hair = np.argwhere(person & f.hair_mask)
    ys, xs = hair[rng.choice(len(hair), 200, replace=False)].T
    p = _back_project(f, f.depth_clean_mm, ys, xs)
    verts = still_world.strands_base(0.0).reshape(-1, 3)
    nearest = np.sqrt(((p[:, None, :] - verts[None, ::3, :]) ** 2).sum(-1)).min(1)
    assert (
        np.median(nearest) < 0.01
        and np.median(still_world.head.sdf(p @ T_head_base[:3, :3].T + T_head_base[:3, 3])) > 0
    )


def test_kinect_depth_is_noisy_but_close_with_holes(still_world):
    f = still_world.render("left")
    both = (f.depth_mm > 0) & (f.depth_clean_mm < 1200)
    err = f.depth_mm[both].astype(float) - f.depth_clean_mm[both]
    assert 0.3 < np.median(np.abs(err)) < 4.0
    assert 0.0 < (f.depth_mm[f.depth_clean_mm < 1200] == 0).mean() < 0.5


def test_sensor_noise_changes_between_frames_but_the_scene_does_not(still_world):
    a, b = still_world.render("front", 0.0), still_world.render("front", 1 / 30)
    assert np.array_equal(a.depth_clean_mm, b.depth_clean_mm)  # the head is held still
    assert not np.array_equal(a.rgb, b.rgb) and not np.array_equal(a.depth_mm, b.depth_mm)


def test_the_camera_senses_what_a_rendered_frame_shows_to_the_bit(swaying_world):
    """`sense` skips the ground truth, not the sensor: the same colour and depth, noise and sway included."""
    for t in (0.0, 0.7, 2.0):
        rgb, depth_mm = swaying_world.sense("left", t)
        f = swaying_world.render("left", t)
        assert np.array_equal(rgb, f.rgb) and np.array_equal(depth_mm, f.depth_mm)
    assert not np.array_equal(swaying_world.sense("left", 0.0)[1], swaying_world.sense("left", 0.7)[1])


def test_the_person_sways_and_the_ground_truth_moves_with_them(swaying_world):
    a, b = swaying_world.render("left", 0.0), swaying_world.render("left", 2.0)
    assert not np.allclose(a.T_base_head, b.T_base_head)
    moved = np.linalg.norm(a.T_base_head[:3, 3] - b.T_base_head[:3, 3])
    assert 1e-4 < moved < 0.02
    assert (a.hair_mask != b.hair_mask).mean() > 0.0005
    assert np.array_equal(a.T_base_cam, b.T_base_cam)


@pytest.mark.parametrize(
    ("style", "colour", "bound_deg"), [("medium-straight", "brown", 12.0), ("short-curly", "black", 35.0)]
)
def test_ground_truth_orientation_agrees_with_a_structure_tensor(style, colour, bound_deg):
    world = World(HairStyle.parse(style, color=colour, teased=0.2, density=0.6), seed=1, randomize="none", motion=0.0)
    f = world.render("back")
    theta, _ = structure_tensor_orientation(f.rgb)
    sure = f.hair_mask & (f.orientation_confidence > 0.5)
    assert sure.sum() > 2000
    assert np.degrees(np.median(angle_difference(theta[sure], f.orientation[sure]))) < bound_deg
    # A wrong ground truth (rotated a quarter turn) must fail the same check.
    assert np.degrees(np.median(angle_difference(theta[sure], f.orientation[sure] + np.pi / 2))) > 45.0


def test_live_frames_are_fast_once_the_view_is_cached(still_world):
    still_world.render("right", 0.0)
    start = time.perf_counter()
    for i in range(15):
        still_world.render("right", i / 30)
    assert (time.perf_counter() - start) / 15 < 0.1  # >= 30 fps measured by `hairbot sim bench`


def test_sway_as_an_image_warp_stays_close_to_the_exact_projection(swaying_world):
    from sim_world.live_frame import image_motion

    layers = swaying_world.layers("front")
    anchors = swaying_world._live["front"].anchors
    K = layers.camera.K
    T_cam_head = invert_pose(layers.camera.T_base_cam) @ swaying_world.T_base_head_rest
    errors, motion = [], []
    for t in np.linspace(0.5, 20.0, 12):
        delta = swaying_world.motion.delta(t)
        A, _ = image_motion(layers, anchors, swaying_world.T_base_head_rest, delta)
        M = T_cam_head @ delta @ invert_pose(T_cam_head)
        moved = anchors @ M[:3, :3].T + M[:3, 3]
        exact = moved[:, :2] / moved[:, 2:] * K[[0, 1], [0, 1]] + K[:2, 2]
        rest = anchors[:, :2] / anchors[:, 2:] * K[[0, 1], [0, 1]] + K[:2, 2]
        errors.append(np.abs(rest @ A[:, :2].T + A[:, 2] - exact).max(1))
        motion.append(np.abs(exact - rest).max())
    errors = np.concatenate(errors)
    assert max(motion) > 2.0  # the head does move by pixels
    assert np.median(errors) < 1.2 and errors.max() < 3.0  # parallax the affine map cannot follow


def test_a_shift_in_the_seat_moves_the_head_and_its_image_by_the_offset_smoothly():
    from sim_world.head import HeadParams
    from sim_world.live_frame import HeadShift

    style = HairStyle.parse("short-wavy", color="black", teased=0.4, density=0.4)
    mount = HeadParams().pose()
    still = World(style, seed=11, motion=0.0, cameras_around=mount)
    shifted = World(style, seed=11, motion=0.0, cameras_around=mount, shift=HeadShift((0.0, 0.03, 0.0), 1.0, 0.3))
    rest = still.head_pose(0.0)
    assert np.allclose(shifted.head_pose(0.9), rest)
    halfway = shifted.head_pose(1.15)[:3, 3] - rest[:3, 3]
    assert np.allclose(halfway, [0.0, 0.015, 0.0], atol=1e-9)
    after = shifted.head_pose(2.0)
    assert np.allclose(after[:3, 3] - rest[:3, 3], [0.0, 0.03, 0.0]) and np.allclose(after[:3, :3], rest[:3, :3])
    # The image moves with the head: the hair's depth points lie 3 cm over, to a few millimetres.
    a, b = shifted.render("left", 0.0), shifted.render("left", 2.0)
    ya, xa = np.nonzero(a.hair_mask & (a.depth_mm > 0))
    yb, xb = np.nonzero(b.hair_mask & (b.depth_mm > 0))
    moved = _back_project(b, b.depth_mm, yb, xb).mean(0) - _back_project(a, a.depth_mm, ya, xa).mean(0)
    assert abs(moved[1] - 0.03) < 0.006 and abs(moved[0]) < 0.006 and abs(moved[2]) < 0.006, moved
