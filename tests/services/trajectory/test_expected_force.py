"""The preview's expected force: geometry on a flat depth image, and against the sim's contact model."""

from __future__ import annotations

import numpy as np
import pytest

from common.comb import tip_force_n
from common.hair_plane import fit_hair_plane, hair_points
from services.planner.frame_planner import FramePlanner
from services.trajectory.comb_poses import StrokeGeometry, comb_poses
from services.trajectory.expected_force import HAIR_LAYER_M, expected_force
from sim_world.clicks import sample_clicks
from sim_world.contact import ContactModel
from sim_world.settings import SimSettings, build_world

K = np.array([[525.0, 0.0, 320.0], [0.0, 525.0, 240.0], [0.0, 0.0, 1.0]])


def _flat_hair(distance_m: float = 0.7) -> tuple[np.ndarray, np.ndarray]:
    """A camera 0.7 m above a flat hair surface at base z = 0, looking straight down; (depth_mm, T_base_cam)."""
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])  # camera z = base -z
    T[2, 3] = distance_m
    return np.full((480, 640), int(distance_m * 1000), np.uint16), T


def _strokes_at(depths_m: np.ndarray) -> np.ndarray:
    """One comb pose per depth (m) below z = 0, teeth down, spine along base x, around the image centre."""
    poses = np.repeat(np.eye(4)[None], len(depths_m), axis=0)
    poses[:, :3, :3] = np.diag([1.0, -1.0, -1.0])
    poses[:, 0, 3] = np.linspace(-0.01, 0.01, len(depths_m))
    poses[:, 2, 3] = -np.asarray(depths_m)
    return poses


def test_on_a_flat_surface_the_estimate_is_the_law_at_the_tips_depth_and_grows_with_depth():
    depth_mm, T = _flat_hair()
    depths = np.array([-0.01, 0.0, 0.005, 0.01, 0.02, 0.035])
    estimates = [expected_force(_strokes_at([d]), depth_mm, K, T).peak_n for d in depths]
    assert estimates[:2] == [0.0, 0.0], "above or at the surface the comb feels nothing"
    assert np.all(np.diff(estimates[1:]) > 0), estimates
    assert estimates[3] == pytest.approx(float(tip_force_n(np.array(0.01), HAIR_LAYER_M)), abs=0.02)  # depth to 1 mm
    assert estimates[-1] > 3.0, "past the layer the scalp stiffens"
    peak = expected_force(_strokes_at(depths), depth_mm, K, T)
    assert peak.pose == len(depths) - 1 and peak.peak_n == pytest.approx(estimates[-1])


def test_tips_with_no_depth_under_them_count_as_no_contact():
    depth_mm, T = _flat_hair()
    depth_mm[:] = 0
    assert expected_force(_strokes_at([0.01]), depth_mm, K, T).peak_n == 0.0


@pytest.fixture(scope="module")
def left_view():
    world = build_world(SimSettings(motion=0.0))  # the default scene, still
    frame = world.render("left", 0.0)
    return world, frame, fit_hair_plane(hair_points(frame.hair_mask, frame.depth_mm, frame.K, 0.001))


def _stroke(frame, plane, click, comb_depth_m: float) -> np.ndarray:
    pixels = FramePlanner(frame.rgb, frame.hair_mask).plan(click, "image").points
    comb = comb_poses(pixels, frame.depth_mm, frame.K, frame.T_base_cam, plane, StrokeGeometry(comb_depth_m=comb_depth_m))
    return comb.poses[comb.stroke]


def test_the_estimate_follows_the_sim_contact_model_on_strokes_in_the_hair(left_view):
    """Tolerance: on strokes whose tips stay in the sim's hair layer (no scalp contact), the estimate
    is never more than 0.5 N under the sim's peak force, and off by at most 0.5 N in the median.
    Where a tip reaches the scalp (thin hair, a comb end on the ear) the sim's force is far above
    anything the seen surface predicts; the force stop covers those (KINEMATICS.md)."""
    world, frame, plane = left_view
    model, T_head = ContactModel(world.head, world.hair_layer()), world.head_pose(0.0)
    errors = []
    for click in sample_clicks(frame.hair_mask, 8, np.random.default_rng(1)):
        poses = _stroke(frame, plane, (float(click[0]), float(click[1])), 0.01)
        contacts = [model.force(T, T_head) for T in poses]
        if any(c.scalp_depth_m > 0 for c in contacts):
            continue
        sim = max(c.force_n for c in contacts)
        estimate = expected_force(poses, frame.depth_mm, frame.K, frame.T_base_cam).peak_n
        errors.append(estimate - sim)
    assert len(errors) >= 4, "too few strokes stayed in the hair to compare"
    assert min(errors) >= -0.5 and np.median(np.abs(errors)) <= 0.5, np.round(errors, 2)


def test_a_deeper_comb_gives_a_larger_estimate_on_the_sim_frame(left_view):
    _, frame, plane = left_view
    click = tuple(float(v) for v in sample_clicks(frame.hair_mask, 1, np.random.default_rng(3))[0])
    estimates = [expected_force(_stroke(frame, plane, click, d), frame.depth_mm, frame.K, frame.T_base_cam).peak_n
                 for d in (0.0, 0.005, 0.01, 0.015)]
    assert np.all(np.diff(estimates) > 0), estimates
