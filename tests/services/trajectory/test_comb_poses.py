"""Pixel path -> 3D points -> comb poses, on depth images of a known plane and a known sphere."""

from __future__ import annotations

import numpy as np
import pytest

from common.hair_plane import HairPlane, fit_hair_plane, hair_points
from common.jaco import model as jm
from services.trajectory.comb_poses import StrokeGeometry, comb_poses, stroke_rotations, tilted, turned_half
from services.trajectory.depth_lookup import MissingDepthError, lookup_depth, smooth_along_path
from sim_world import sphere_scene as hs

K = hs.KINECT_K


def _plane_depth(normal_cam: np.ndarray, point_cam: np.ndarray) -> np.ndarray:
    """Depth image (mm) of the plane n . (X - p) = 0 seen by the camera."""
    xs, ys = np.meshgrid(np.arange(640), np.arange(480))
    rays = np.stack([(xs - K[0, 2]) / K[0, 0], (ys - K[1, 2]) / K[1, 1], np.ones(xs.shape)], -1)
    z = (normal_cam @ point_cam) / (rays @ normal_cam)
    return np.round(z * 1000).astype(np.uint16)


TILTED_NORMAL = np.array([0.3, -0.2, -1.0]) / np.linalg.norm([0.3, -0.2, -1.0])
PLANE_POINT = np.array([0.0, 0.0, 0.8])


def test_hair_plane_fit_recovers_the_plane_with_its_normal_toward_the_camera():
    depth = _plane_depth(TILTED_NORMAL, PLANE_POINT)
    plane = fit_hair_plane(hair_points(np.ones(depth.shape, bool), depth, K, 0.001))
    assert abs(plane.normal @ TILTED_NORMAL) > 0.9999
    assert plane.normal @ -plane.point > 0  # points at the camera, i.e. out of the hair
    assert abs((plane.point - PLANE_POINT) @ TILTED_NORMAL) < 1e-3


def test_depth_lookup_fills_holes_from_neighbours_and_refuses_large_ones():
    depth = _plane_depth(TILTED_NORMAL, PLANE_POINT)
    pixels = np.array([[100.0, 100.0], [320.0, 240.0], [500.0, 400.0]])
    truth, _ = lookup_depth(depth, pixels)
    holed = depth.copy()
    holed[235:246, 315:326] = 0  # an 11 x 11 hole around the middle pixel
    z, filled = lookup_depth(holed, pixels)
    assert filled.tolist() == [False, True, False]
    np.testing.assert_allclose(z, truth, atol=0.004)
    holed[200:281, 280:361] = 0  # 81 x 81: farther than 8 px from any depth
    with pytest.raises(MissingDepthError) as error:
        lookup_depth(holed, pixels, max_hole_radius_px=8)
    assert error.value.indices.tolist() == [1]


def test_stroke_frames_follow_the_projected_tangent():
    normal = np.array([0.0, 0.0, 1.0])
    t = np.linspace(0, 1, 50)
    points = np.column_stack([0.1 * t, 0.05 * np.sin(3 * t), 0.02 * t])  # climbs out of the plane too
    R = stroke_rotations(points, normal)
    np.testing.assert_allclose(R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0)
    np.testing.assert_allclose(R[:, :, 2], np.broadcast_to(-normal, (50, 3)))
    tangent = np.column_stack([0.1 * np.ones(50), 0.15 * np.cos(3 * t), np.zeros(50)])  # d/dt, projected
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    assert np.min(np.sum(R[:, :, 1] * tangent, axis=1)) > 0.999  # along the direction of travel


def test_comb_poses_on_a_plane_sit_below_the_surface_with_approach_and_retreat_along_the_normal():
    depth = _plane_depth(TILTED_NORMAL, PLANE_POINT)
    plane = HairPlane(PLANE_POINT, -TILTED_NORMAL * 3.0)  # any length, either sign: normalised, flipped to the camera
    T_base_cam = hs.camera_pose("front")
    pixels = np.column_stack([np.linspace(250, 400, 80), 200 + 30 * np.sin(np.linspace(0, 3, 80))])
    geometry = StrokeGeometry(comb_depth_m=0.012, approach_offset_m=0.05, retreat_offset_m=0.04)
    result = comb_poses(pixels, depth, K, T_base_cam, plane, geometry)
    poses, stroke = result.poses, result.stroke
    normal_base = T_base_cam[:3, :3] @ plane.normal
    assert stroke.stop - stroke.start == 80
    # Teeth into the hair, tips comb_depth below the surface points.
    np.testing.assert_allclose(poses[:, :3, 2], np.broadcast_to(-normal_base, (len(poses), 3)), atol=1e-12)
    np.testing.assert_allclose(poses[stroke, :3, 3], result.surface_points - 0.012 * normal_base, atol=1e-12)
    # Surface points lie on the plane (to the depth image's 1 mm quantisation).
    on_plane = (np.linalg.inv(T_base_cam) @ np.c_[result.surface_points, np.ones(80)].T)[:3].T
    assert np.max(np.abs((on_plane - PLANE_POINT) @ TILTED_NORMAL)) < 2e-3
    # Approach starts 5 cm above the first surface point and comes straight down the normal.
    start, first = poses[0, :3, 3], result.surface_points[0]
    np.testing.assert_allclose(start, first + 0.05 * normal_base, atol=1e-12)
    approach = poses[: stroke.start, :3, 3] - first
    assert np.allclose(np.cross(approach, normal_base), 0, atol=1e-12)
    np.testing.assert_allclose(poses[-1, :3, 3], result.surface_points[-1] + 0.04 * normal_base, atol=1e-12)
    assert np.max(np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1)) <= geometry.line_step_m + 1e-9


class _ScalpUnderTheHair:
    """A skull model (duck-typed SkullKeepOut) whose scalp lies `gap(x)` under a point: thin hair at
    one end of the stroke, thick at the other."""

    def __init__(self, x0: float, x1: float) -> None:
        self.x0, self.x1 = x0, x1

    def gap(self, points: np.ndarray) -> np.ndarray:
        return 0.005 + 0.035 * (points[..., 0] - self.x0) / (self.x1 - self.x0)

    def intrusion(self, points: np.ndarray) -> np.ndarray:
        return -self.gap(points)


def test_thin_hair_over_the_skull_model_is_combed_shallower():
    depth = _plane_depth(TILTED_NORMAL, PLANE_POINT)
    plane = HairPlane(PLANE_POINT, TILTED_NORMAL)
    T_base_cam = hs.camera_pose("front")
    pixels = np.column_stack([np.linspace(250, 400, 80), np.full(80, 200.0)])
    geometry = StrokeGeometry(comb_depth_m=0.012, scalp_clearance_m=0.01)
    free = comb_poses(pixels, depth, K, T_base_cam, plane, geometry)
    x = free.surface_points[:, 0]
    skull = _ScalpUnderTheHair(x.min(), x.max())
    capped = comb_poses(pixels, depth, K, T_base_cam, plane, geometry, skull)
    normal_base = T_base_cam[:3, :3] @ plane.normal
    tip_depth = (capped.surface_points - capped.poses[capped.stroke, :3, 3]) @ normal_base
    expected = np.clip(skull.gap(capped.surface_points) - 0.01, 0.0, 0.012)
    np.testing.assert_allclose(tip_depth, expected, atol=1e-12)
    assert tip_depth.min() == 0.0 and tip_depth.max() == pytest.approx(0.012), "both ends of the range are met"
    above_scalp = skull.gap(capped.surface_points) - tip_depth
    assert np.all((above_scalp >= 0.01 - 1e-12) | (tip_depth == 0)), "1 cm above the scalp, or on the hair where it is thinner"


def test_turned_half_keeps_the_teeth_and_reverses_the_sweep():
    poses = np.tile(np.eye(4), (3, 1, 1))
    turned = turned_half(poses)
    np.testing.assert_allclose(turned[:, :3, 2], poses[:, :3, 2])
    np.testing.assert_allclose(turned[:, :3, 1], -poses[:, :3, 1])
    np.testing.assert_allclose(np.linalg.det(turned[:, :3, :3]), 1.0)


def test_smoothing_keeps_ends_and_straight_lines():
    line = np.column_stack([np.linspace(0, 1, 20), np.zeros(20), np.zeros(20)])
    np.testing.assert_allclose(smooth_along_path(line, 5), line, atol=1e-12)
    noisy = line + np.r_[0, 0.01, -0.01] * np.resize([1, -1], 20)[:, None]
    smoothed = smooth_along_path(noisy, 5)
    np.testing.assert_allclose(smoothed[[0, -1]], noisy[[0, -1]])
    assert np.max(np.abs(smoothed[2:-2, 1])) < 0.005


def test_a_sharp_bend_gets_interpolated_poses_that_keep_every_path_point():
    depth = _plane_depth(TILTED_NORMAL, PLANE_POINT)
    plane = HairPlane(PLANE_POINT, TILTED_NORMAL)
    T_base_cam = hs.camera_pose("front")
    # Two 60-pixel legs at a right angle, 6 px apart: ~9 mm between points at 0.8 m, a 90 degree turn.
    leg = np.arange(0, 60, 6.0)
    pixels = np.vstack([np.column_stack([250 + leg, np.full(10, 200.0)]), np.column_stack([np.full(10, 310.0), 206 + leg])])
    geometry = StrokeGeometry(smoothing_points=1, tangent_half_window_m=0.0)
    result = comb_poses(pixels, depth, K, T_base_cam, plane, geometry)
    stroke = result.poses[result.stroke]
    steps = np.linalg.norm(np.diff(stroke[:, :3, 3], axis=0), axis=1)
    turns = np.linalg.norm(jm.rotation_error(stroke[1:, :3, :3], stroke[:-1, :3, :3]), axis=1)
    assert len(stroke) > 2 * len(pixels)  # the 9 mm spacing alone doubles it
    assert steps.max() <= geometry.line_step_m + 1e-9 and turns.max() <= geometry.turn_step_rad + 1e-9
    # Every path point's own pose is still there, in order, and the rotations stay orthonormal.
    normal = T_base_cam[:3, :3] @ plane.normal
    tips = result.surface_points - geometry.comb_depth_m * normal
    nearest = np.argmin(np.linalg.norm(stroke[None, :, :3, 3] - tips[:, None], axis=2), axis=1)
    assert np.all(np.diff(nearest) > 0)
    np.testing.assert_allclose(stroke[nearest, :3, 3], tips, atol=1e-12)
    R = stroke[:, :3, :3]
    np.testing.assert_allclose(R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=1e-9)


def test_the_tangent_window_ignores_wiggles_shorter_than_the_comb():
    normal = np.array([0.0, 0.0, 1.0])
    s = np.linspace(0.0, 0.15, 76)  # 2 mm spacing along x, with a 1 mm wiggle every 8 mm
    points = np.column_stack([s, 0.001 * np.sin(2 * np.pi * s / 0.008), np.zeros_like(s)])
    along = np.degrees(np.arccos(np.abs(stroke_rotations(points, normal, 0.015)[:, 0, 1])))
    neighbours = np.degrees(np.arccos(np.abs(stroke_rotations(points, normal, 0.0)[:, 0, 1])))
    assert neighbours.max() > 20.0  # the paper's centred difference follows every wiggle
    assert along[8:-8].max() < 5.0  # a 3 cm window sees the line (the ends have one side only)


def test_a_tilted_comb_keeps_its_path_and_sweep_and_leans_its_teeth_by_the_angle():
    poses = np.tile(np.eye(4), (3, 1, 1))
    poses[:, :3, 3] = [[0.1, 0.2, 0.3], [0.1, 0.25, 0.3], [0.1, 0.3, 0.3]]
    leaned = tilted(poses, np.radians(15.0))
    np.testing.assert_allclose(leaned[:, :3, 3], poses[:, :3, 3])  # the same path
    np.testing.assert_allclose(leaned[:, :3, 1], poses[:, :3, 1])  # the same sweep (tool y)
    cos = np.einsum("ij,ij->i", leaned[:, :3, 2], poses[:, :3, 2])
    np.testing.assert_allclose(cos, np.cos(np.radians(15.0)))  # the teeth lean by 15 degrees
    np.testing.assert_allclose(np.linalg.det(leaned[:, :3, :3]), 1.0)


def test_a_yawed_comb_keeps_its_teeth_and_turns_its_row_about_them():
    from services.trajectory.comb_poses import yawed

    poses = np.tile(np.eye(4), (3, 1, 1))
    poses[:, :3, 3] = [[0.1, 0.0, 0.5], [0.1, 0.01, 0.5], [0.1, 0.02, 0.5]]
    turned = yawed(poses, np.radians(20.0))
    np.testing.assert_allclose(turned[:, :3, 3], poses[:, :3, 3])  # the same path
    np.testing.assert_allclose(turned[:, :3, 2], poses[:, :3, 2], atol=1e-12)  # the teeth still point the same way
    assert np.degrees(np.arccos(turned[0, :3, 1] @ poses[0, :3, 1])) == pytest.approx(20.0)
    np.testing.assert_allclose(yawed(turned, -np.radians(20.0)), poses, atol=1e-12)
