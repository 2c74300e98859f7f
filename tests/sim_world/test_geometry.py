import numpy as np
import pytest

from common.geometry import KINECT_V1_K, look_at
from sim_world.camera import view_camera
from sim_world.head import Head, HeadParams


def test_views_look_at_the_head_centre_from_the_named_side():
    head = Head(HeadParams())
    centre = head.T_base_head[:3, 3]
    for view, axis, sign in (("front", 0, 1), ("left", 1, 1), ("right", 1, -1), ("back", 0, -1)):
        cam = view_camera(view, head.T_base_head)
        px, z = cam.project(centre[None])
        assert np.allclose(px[0], KINECT_V1_K[:2, 2], atol=1e-6)
        assert z[0] == pytest.approx(0.8, abs=1e-6)
        offset = cam.T_base_cam[:3, 3] - centre
        assert sign * offset[axis] > 0.7 and offset[2] > 0.0  # on that side, a little above


def test_look_at_gives_a_right_handed_opencv_frame():
    T = look_at(np.array([1.0, 0.2, 0.5]), np.array([0.0, 0.0, 0.3]))
    R = T[:3, :3]
    assert np.allclose(R.T @ R, np.eye(3)) and np.linalg.det(R) == pytest.approx(1.0)
    assert R[2, 1] < 0  # image "down" points down in the world


def test_unknown_view_is_rejected_with_the_list():
    with pytest.raises(ValueError, match="front"):
        view_camera("top", np.eye(4))


def test_signed_distance_is_negative_inside_positive_outside():
    head = Head(HeadParams(scale=1.05))
    inside = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -0.2]])
    outside = np.array([[0.0, 0.0, 0.3], [0.3, 0.0, 0.0], [0.0, 0.3, 0.05]])
    assert (head.sdf(inside) < 0).all() and (head.sdf(outside) > 0).all()
    assert head.sdf(np.array([[0.0, 0.0, 0.3]]))[0] == pytest.approx(0.3 - 0.118 * 1.05, abs=0.01)


def test_projection_onto_the_surface_and_normals():
    head = Head(HeadParams())
    rng = np.random.default_rng(0)
    u = rng.normal(size=(200, 3))
    u[:, 2] = np.abs(u[:, 2])  # the upper head, where hair roots and combs are
    p = head.project_to_surface(0.15 * u / np.linalg.norm(u, axis=1, keepdims=True))
    assert np.abs(head.sdf(p)).max() < 2e-4
    n = head.normal(p)
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    assert (head.sdf(p + 0.005 * n) > 0.0035).all()  # the field is a close bound, not exact


def test_hair_grows_above_the_hairline_not_on_the_face():
    head = Head(HeadParams())
    forehead_low = head.project_to_surface(np.array([[0.12, 0.0, 0.0]]))
    crown = head.project_to_surface(np.array([[0.0, 0.0, 0.2]]))
    assert head.above_hairline_m(forehead_low)[0] < 0 < head.above_hairline_m(crown)[0]


def test_a_mounted_camera_stays_put_while_the_person_moves():
    """[sim] camera_follows_head = false: the views are placed around the default head pose, so a
    person sitting 6 cm to the side is seen 6 cm to the side (the default moves the camera along)."""
    from sim_world.settings import SimSettings, build_world

    base = SimSettings(motion=0.0, view="front")
    moved = {"head_y_m": base.head_y_m + 0.06}
    still = build_world(base)
    follows = build_world(SimSettings(**{**base.__dict__, **moved}))
    mounted = build_world(SimSettings(**{**base.__dict__, **moved, "camera_follows_head": False}))
    T = still.camera("front").T_base_cam
    assert np.allclose(mounted.camera("front").T_base_cam, T)
    assert np.allclose(follows.camera("front").T_base_cam[:3, 3] - T[:3, 3], [0.0, 0.06, 0.0])
    column = [np.nonzero(w.render("front", 0.0).hair_mask)[1].mean() for w in (still, follows, mounted)]
    assert abs(column[1] - column[0]) < 2.0, "a following camera sees the person where it was"
    # The front camera looks along -x, so base +y is image right: ~525 px * 0.06 m / 0.8 m = 39 px.
    assert 30.0 < column[2] - column[0] < 50.0, column
