"""Projection of comb poses and of the arm's comb into the camera image."""

import numpy as np

from common.jaco.model import forward_kinematics_frames
from services.ui_bridge.comb_projection import comb_pixel, project_to_pixels

K = np.array([[500.0, 0, 320], [0, 500.0, 240], [0, 0, 1]])


def _camera_looking_along_base_x(at=(0.0, 0.0, 0.0)):
    """Camera at `at`, optical axis +x (base), image x = -y (base), image y = -z (base)."""
    T = np.eye(4)
    T[:3, :3] = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], float)  # columns: camera x, y, z in base
    T[:3, 3] = at
    return T


def test_points_project_where_the_pinhole_model_puts_them():
    T = _camera_looking_along_base_x(at=(0.1, 0.0, 0.3))
    # 1 m ahead, 0.1 m to the camera's left (base +y), 0.2 m up (base +z)
    px = project_to_pixels(np.array([[1.1, 0.1, 0.5]]), K, T)
    np.testing.assert_allclose(px, [[320 - 500 * 0.1, 240 - 500 * 0.2]], atol=1e-9)


def test_points_behind_the_camera_are_dropped():
    T = _camera_looking_along_base_x()
    px = project_to_pixels(np.array([[1.0, 0, 0], [-1.0, 0, 0], [2.0, 0, 0]]), K, T)
    np.testing.assert_allclose(px, [[320, 240], [320, 240]])


def test_the_arm_comb_pixel_is_the_teeth_tips_of_the_documented_comb():
    # comb_tool(): teeth tips 0.10 m along the hand's axis (end-effector z) and 0.03 m along -y.
    q = np.array([0.3, 2.9, 1.3, -2.1, 1.4, 1.2])
    ee = forward_kinematics_frames(q)[-1]
    tips = ee[:3, 3] + 0.10 * ee[:3, 2] - 0.03 * ee[:3, 1]
    T = _camera_looking_along_base_x(at=tips - np.array([0.8, 0.05, -0.02]))
    expected = project_to_pixels(tips[None], K, T)[0]
    np.testing.assert_allclose(comb_pixel(q, K, T), expected, atol=1e-6)
    np.testing.assert_allclose(expected, [320 - 500 * 0.05 / 0.8, 240 + 500 * 0.02 / 0.8], atol=1e-6)
