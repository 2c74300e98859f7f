import numpy as np
import pytest

from sim_world.combing import leading_face, resample_poses
from sim_world.strokes import surface_stroke, to_base
from sim_world.style import HairStyle
from sim_world.world import World


def _teased_world() -> World:
    return World(
        HairStyle.parse("medium-straight", color="brown", teased=0.8, density=0.4), seed=2, randomize="none", motion=0.0
    )


def _comb(world: World, across: bool, strokes: int = 6) -> None:
    for y in np.linspace(-0.06, 0.06, strokes):
        poses = surface_stroke(world.head, world.style, np.array([-0.06, y, 0.10]), 0.18, 0.003, across=across)
        world.apply_stroke(*to_base(poses, world.head_pose(0.0)), 0.05, 0.03)


def test_strokes_along_the_flow_make_the_hair_neater():
    world = _teased_world()
    roots = world.strands.points[:, 0].copy()
    lengths = world.strands.rest_len.copy()
    before = world.neatness()
    _comb(world, across=False)
    after = world.neatness()
    assert after["misalignment_deg"] < before["misalignment_deg"] - 0.3
    assert after["aligned_fraction"] > before["aligned_fraction"] + 0.01
    assert np.array_equal(world.strands.points[:, 0], roots)  # roots stay in the scalp
    seg = np.linalg.norm(np.diff(world.strands.points, axis=1), axis=-1)
    assert np.allclose(seg, lengths, atol=1e-6)  # strands do not stretch
    assert world.head.sdf(world.strands.points[:, 1:].reshape(-1, 3)).min() > 0.0


def test_strokes_across_the_flow_do_not():
    world = _teased_world()
    before = world.neatness()
    _comb(world, across=True)
    after = world.neatness()
    assert after["misalignment_deg"] > before["misalignment_deg"]
    assert after["aligned_fraction"] < before["aligned_fraction"]


def test_a_comb_above_the_hair_touches_nothing():
    world = _teased_world()
    points = world.strands.points.copy()
    poses = surface_stroke(world.head, world.style, np.array([-0.06, 0.0, 0.10]), 0.15, 0.12)
    result = world.apply_stroke(*to_base(poses, world.head_pose(0.0)), 0.05, 0.03)
    assert result.strands_moved == 0 and np.array_equal(world.strands.points, points)


def test_a_stroke_changes_what_the_camera_sees():
    world = _teased_world()
    before = world.render("back").rgb.astype(int)
    _comb(world, across=False, strokes=2)
    after = world.render("back").rgb.astype(int)
    assert np.abs(after - before).mean() > 1.0


def test_resampled_poses_are_close_and_orthonormal():
    a, b = np.eye(4), np.eye(4)
    b[:3, 3] = [0.0, 0.1, 0.0]
    poses = resample_poses(np.array([a, b]), 0.003)
    assert np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1).max() <= 0.003 + 1e-9
    for T in poses:
        assert np.allclose(T[:3, :3].T @ T[:3, :3], np.eye(3), atol=1e-9)


def test_bad_stroke_arguments_are_rejected():
    world = _teased_world()
    with pytest.raises(ValueError):
        world.apply_stroke(np.eye(4)[None].repeat(3, 0), np.zeros(2), 0.05, 0.03)
    with pytest.raises(ValueError):
        world.apply_stroke(np.eye(4)[None].repeat(2, 0), np.zeros(2), 0.0, 0.03)


def test_a_comb_turned_by_pi_combs_the_same():
    """The planner may run the comb with either face leading; the hair only feels its motion."""
    turned, plain = _teased_world(), _teased_world()
    for y in np.linspace(-0.06, 0.06, 3):
        poses = surface_stroke(plain.head, plain.style, np.array([-0.06, y, 0.10]), 0.18, 0.003)
        back = poses.copy()
        back[:, :3, :2] *= -1.0
        plain.apply_stroke(*to_base(poses, plain.head_pose(0.0)), 0.05, 0.03)
        turned.apply_stroke(*to_base(back, turned.head_pose(0.0)), 0.05, 0.03)
    assert np.allclose(turned.strands.points, plain.strands.points, atol=1e-9)


def test_leading_face_turns_only_poses_moving_backwards():
    a, b, c = np.eye(4), np.eye(4), np.eye(4)
    b[:3, 3], c[:3, 3] = [0.0, -0.01, 0.0], [0.0, -0.01, -0.02]  # back along y, then along the teeth
    faced = leading_face(np.array([a, b, c]))
    assert np.allclose(faced[1, :3, 1], [0, -1, 0]) and np.allclose(faced[2, :3, 1], [0, -1, 0])
    assert np.allclose(faced[1, :3, 2], [0, 0, 1])  # the teeth are unchanged


def test_a_densely_logged_stroke_combs_as_a_sparse_one():
    """An arm logs a pose every few milliseconds: the hair must not feel the sampling rate."""
    dense, sparse = _teased_world(), _teased_world()
    poses = surface_stroke(sparse.head, sparse.style, np.array([-0.06, 0.0, 0.10]), 0.18, 0.003)
    sparse.apply_stroke(*to_base(poses, sparse.head_pose(0.0)), 0.05, 0.03)
    fine = resample_poses(poses, 0.0002)
    dense.apply_stroke(*to_base(fine, dense.head_pose(0.0)), 0.05, 0.03)
    moved = np.linalg.norm(sparse.strands.points - _teased_world().strands.points, axis=-1).max(1) > 0.001
    gap = np.linalg.norm(dense.strands.points - sparse.strands.points, axis=-1)[moved]
    assert moved.sum() > 50 and np.median(gap) < 0.001  # it was 4.5 mm when each logged pose was a step
    assert abs(dense.neatness()["misalignment_deg"] - sparse.neatness()["misalignment_deg"]) < 0.05


def test_a_comb_moving_along_its_teeth_moves_no_hair():
    """Into the hair and out again, as an approach and a retreat go: the teeth slide between strands,
    whichever way the comb was turned when it got there."""
    world = _teased_world()
    points = world.strands.points.copy()
    pose = surface_stroke(world.head, world.style, np.array([-0.06, 0.0, 0.10]), 0.18, 0.003)[5]
    for face in (1.0, -1.0):
        line = np.repeat(pose[None], 12, axis=0)
        line[:, :3, :2] *= face
        line[:, :3, 3] -= np.linspace(0.03, -0.003, 12)[:, None] * pose[:3, 2]  # from 3 cm out to the tips' depth
        world.apply_stroke(*to_base(np.concatenate([line, line[::-1]]), world.head_pose(0.0)), 0.05, 0.03)
    assert np.array_equal(world.strands.points, points)
