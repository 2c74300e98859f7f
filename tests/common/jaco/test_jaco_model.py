"""The JACO 2 model: numpy FK and Jacobian against pytorch-kinematics, finite differences and
Kinova's own URDF, an independent description of the same arm."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from common.jaco import model as jm
from common.jaco.urdf import pk_chain, urdf

RNG = np.random.default_rng(7)
RANDOM_Q = RNG.uniform(-2 * np.pi, 2 * np.pi, (64, 6))


def _rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    def axis(i: int, angle: float) -> np.ndarray:
        c, s = np.cos(angle), np.sin(angle)
        j, k = [(1, 2), (2, 0), (0, 1)][i]
        R = np.eye(3)
        R[j, j], R[j, k], R[k, j], R[k, k] = c, -s, s, c
        return R

    return axis(2, yaw) @ axis(1, pitch) @ axis(0, roll)


def _kinova_urdf_end_effector(q: np.ndarray) -> np.ndarray:
    """End-effector pose from the joint origins of Kinova's j2n6s300 URDF (kinova-ros,
    kinova_description/urdf/j2n6s300.xacro): xyz, rpy per joint, each joint turning about its z."""
    pi = np.pi
    joints = [((0, 0, 0.15675), (0, pi, 0)), ((0, 0.0016, -0.11875), (-pi / 2, 0, pi)), ((0, -0.410, 0), (0, pi, 0)),
              ((0, 0.2073, -0.0114), (-pi / 2, 0, pi)), ((0, -0.03703, -0.06414), (pi / 3, 0, pi)),
              ((0, -0.03703, -0.06414), (pi / 3, 0, pi))]
    pose = np.eye(4)
    for (xyz, rpy), angle in zip(joints, q):
        origin = np.eye(4)
        origin[:3, :3], origin[:3, 3] = _rpy(*rpy), xyz
        turn = np.eye(4)
        turn[:3, :3] = _rpy(0, 0, angle)
        pose = pose @ origin @ turn
    end = np.eye(4)
    end[:3, :3], end[:3, 3] = _rpy(pi, 0, pi / 2), (0, 0, -0.16)
    return pose @ end


@pytest.mark.parametrize("tool", [None, jm.comb_tool()], ids=["flange", "comb"])
def test_numpy_fk_and_jacobian_match_pytorch_kinematics(tool):
    chain = pk_chain(tool)
    q = torch.tensor(RANDOM_Q)
    expected_pose = chain.forward_kinematics(q).get_matrix().numpy()
    J, pose = jm.jacobian(RANDOM_Q, tool)
    # pk's URDF parser keeps joint origins in float32: agreement to ~3e-7, not 1e-12.
    np.testing.assert_allclose(jm.forward_kinematics(RANDOM_Q, tool), expected_pose, atol=2e-6)
    np.testing.assert_allclose(pose, expected_pose, atol=2e-6)
    np.testing.assert_allclose(J, chain.jacobian(q).numpy(), atol=2e-6)


def test_large_batches_of_fk_give_the_frames_of_small_ones():
    # Above jm._BATCH configurations FK takes its vectorised path: it must give the same frames.
    q = np.random.default_rng(3).uniform(-7, 7, (2 * jm._BATCH + 3, 6))
    small = np.concatenate([jm.forward_kinematics_frames(q[i : i + 50]) for i in range(0, len(q), 50)])
    np.testing.assert_allclose(jm.forward_kinematics_frames(q), small, atol=1e-12)
    np.testing.assert_allclose(jm.forward_kinematics_frames(q[:-1].reshape(2, -1, 6)).reshape(small[:-1].shape), small[:-1], atol=1e-12)


def test_jacobian_matches_finite_differences_of_fk():
    tool = jm.comb_tool()
    for q in RANDOM_Q[:8]:
        J, pose = jm.jacobian(q, tool)
        for i in range(6):
            step = np.zeros(6)
            step[i] = 1e-6
            ahead, behind = jm.forward_kinematics(q + step, tool), jm.forward_kinematics(q - step, tool)
            np.testing.assert_allclose((ahead[:3, 3] - behind[:3, 3]) / 2e-6, J[:3, i], atol=1e-6)
            omega = jm.rotation_error(ahead[:3, :3], behind[:3, :3]) / 2e-6
            np.testing.assert_allclose(omega, J[3:, i], atol=1e-6)


def test_dh_model_agrees_with_kinovas_urdf_in_sdk_angles():
    # Two independent descriptions of the arm, both driven by the SDK's joint angles.
    for q in np.vstack([jm.HOME_Q, RANDOM_Q[:16]]):
        np.testing.assert_allclose(jm.forward_kinematics(q), _kinova_urdf_end_effector(q), atol=3e-4)


def test_home_pose_is_kinovas_home():
    # Kinova's home: hand ~0.21 m forward, ~0.26 m to the right, ~0.51 m up, pointing forward.
    pose = jm.forward_kinematics(jm.HOME_Q)
    np.testing.assert_allclose(pose[:3, 3], [0.214, -0.258, 0.511], atol=2e-3)
    assert pose[0, 2] > 0.85  # end-effector z (out of the hand) points mostly along base +x


def test_arm_stretched_up_is_vertical_and_below_its_total_length():
    up = np.array([0.0, np.pi, np.pi, 0.0, 0.0, 0.0])  # upper arm, forearm and hand in line
    pose = jm.forward_kinematics(up)
    np.testing.assert_allclose(pose[:3, 2], [0, 0, 1], atol=1e-9)
    total = jm.D1 + jm.D2 + jm.D3 + jm.D4 + jm.D5 + jm.D6  # 1.201 m
    assert total - 0.05 < pose[2, 3] < total
    assert np.hypot(pose[0, 3], pose[1, 3]) < 0.07  # the curved wrist sets the hand off the axis


def test_comb_tool_frame_is_right_handed_with_teeth_beside_the_hand():
    tool = jm.comb_tool(handle_m=0.1, teeth_m=0.03)
    R = tool.T_ee_tool[:3, :3]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R[:, 0], [0, 0, 1])  # spine along the hand's axis
    np.testing.assert_allclose(tool.T_ee_tool[:3, 3], [0, -0.03, 0.1])


def test_a_tilted_comb_leans_the_hand_toward_the_teeth_with_the_handle_out_of_the_hair():
    tilt = np.radians(20.0)
    T_tool_ee = np.linalg.inv(jm.comb_tool(handle_m=0.1, teeth_m=0.03, tilt_rad=tilt).T_ee_tool)
    hand_axis, flange = T_tool_ee[:3, 2], T_tool_ee[:3, 3]  # in tool coordinates: x spine, z teeth
    assert np.degrees(np.arccos(hand_axis[0])) == pytest.approx(20.0)  # off the spine by the tilt...
    assert hand_axis[1] == pytest.approx(0.0, abs=1e-12) and hand_axis[2] > 0  # ...toward the teeth
    # The hand holds the handle 0.1 m back along its axis from the spine, 3 cm above the teeth tips.
    np.testing.assert_allclose(flange, -0.03 * np.array([0, 0, 1.0]) - 0.1 * hand_axis, atol=1e-12)
    assert flange[2] < -0.03  # farther out of the hair than the untilted handle
    np.testing.assert_allclose(jm.comb_tool(tilt_rad=0.0).T_ee_tool, jm.comb_tool().T_ee_tool)


def test_tool_and_limits_reject_bad_input():
    with pytest.raises(ValueError):
        jm.Tool("bent", np.diag([1.0, 1.0, 2.0, 1.0]))
    with pytest.raises(ValueError):
        jm.JointLimits(velocity=np.ones(5))
    with pytest.raises(ValueError):
        jm.JointLimits(jerk=-np.ones(6))


def test_rotation_error_is_the_rotation_vector_even_near_pi():
    for angle in (1e-8, 0.3, np.pi - 1e-9, np.pi):
        axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
        K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        R = np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K
        vector = jm.rotation_error(R, np.eye(3))
        assert np.linalg.norm(vector) == pytest.approx(angle, abs=1e-7)
        assert abs(vector @ axis) == pytest.approx(angle, abs=1e-7)


def test_urdf_marks_only_joints_2_and_3_as_bounded():
    text = urdf()
    assert text.count('type="revolute"') == 2 and text.count('type="continuous"') == 4
    low, high = pk_chain().get_joint_limits()
    np.testing.assert_allclose(low[1:3], np.radians([47, 19]))
    np.testing.assert_allclose(high[1:3], np.radians([313, 341]))
