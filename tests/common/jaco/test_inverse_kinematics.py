"""IK along a path: round trips through FK, continuity, and honest failure reports."""

from __future__ import annotations

import numpy as np

from common.jaco import model as jm
from common.jaco.inverse_kinematics import IKFailure, IKSettings, finish_path, finish_paths, solve_batch, solve_path

TOOL = jm.comb_tool()
LIMITS = jm.JointLimits()


def _smooth_joint_path(n: int = 60) -> np.ndarray:
    """A joint path around HOME, far from joint limits and the wrist singularity (q5 = 0, pi)."""
    t = np.linspace(0.0, 1.0, n)[:, None]
    return jm.HOME_Q + np.array([0.25, 0.15, -0.2, 0.3, 0.2, -0.4]) * np.sin(np.pi * t)


def test_round_trip_single_poses_from_perturbed_seeds():
    rng = np.random.default_rng(3)
    q_true = jm.HOME_Q + rng.uniform(-0.4, 0.4, (40, 6))
    targets = jm.forward_kinematics(q_true, TOOL)
    q, pos_err, rot_err, _ = solve_batch(targets, q_true + rng.uniform(-0.15, 0.15, (40, 6)), TOOL, LIMITS, IKSettings())
    reached = jm.forward_kinematics(q, TOOL)
    np.testing.assert_allclose(reached[:, :3, 3], targets[:, :3, 3], atol=1e-4)
    assert np.all(np.linalg.norm(jm.rotation_error(targets[:, :3, :3], reached[:, :3, :3]), axis=1) < 1e-3)
    assert np.all(pos_err < 1e-4) and np.all(rot_err < 1e-3)


def test_path_round_trip_is_continuous_and_complete():
    q_true = _smooth_joint_path()
    targets = jm.forward_kinematics(q_true, TOOL)
    result = solve_path(targets, q_true[0] + 0.05, TOOL)
    assert result.reachable and len(result.q) == len(targets)
    reached = jm.forward_kinematics(result.q, TOOL)
    np.testing.assert_allclose(reached[:, :3, 3], targets[:, :3, 3], atol=1e-4)
    # Same branch as the generating path: no flips, joints follow it closely.
    assert np.max(np.abs(np.diff(result.q, axis=0))) < 0.05
    np.testing.assert_allclose(result.q, q_true, atol=1e-2)


def test_continuous_joints_stay_near_their_predecessor_across_a_full_turn():
    q_true = _smooth_joint_path()
    q_true[:, 5] = np.linspace(0.0, 2.5 * np.pi, len(q_true))  # joint 6 turns past 2 pi
    targets = jm.forward_kinematics(q_true, TOOL)
    result = solve_path(targets, q_true[0], TOOL)
    assert result.reachable
    np.testing.assert_allclose(result.q[:, 5], q_true[:, 5], atol=1e-2)  # not wrapped back into [0, 2 pi)


def test_unreachable_poses_are_reported_not_dropped():
    targets = jm.forward_kinematics(_smooth_joint_path(30), TOOL)
    targets[10:13, :3, 3] += [1.5, 0.0, 0.0]  # 1.5 m farther out: beyond the arm's reach
    result = solve_path(targets, _smooth_joint_path(30)[0], TOOL)
    assert not result.reachable and len(result.q) == len(targets)
    assert [r.index for r in result.failures] == [10, 11, 12]
    assert all(r.failure is IKFailure.POSITION and r.position_error_m > 0.1 for r in result.failures)
    assert all(r.failure is None for r in result.reports[13:])  # the rest of the path is still solved


def test_a_path_stopped_at_its_first_failure_finishes_as_if_solved_whole():
    targets = jm.forward_kinematics(_smooth_joint_path(30), TOOL)
    targets[10:13, :3, 3] += [1.5, 0.0, 0.0]
    seed = _smooth_joint_path(30)[0]
    whole = solve_path(targets, seed, TOOL)
    stopped = solve_path(targets, seed, TOOL, until_failure=True)
    assert [r.index for r in stopped.failures] == [10] and len(stopped.reports) == 11
    finished = finish_path(stopped)
    assert finished.reports == whole.reports
    np.testing.assert_array_equal(finished.q, whole.q)
    assert finish_path(finished) is finished  # complete: nothing left to walk
    # Not even the first pose reached: the batch is solved when finishing.
    far = targets.copy()
    far[:2, :3, 3] += [1.5, 0.0, 0.0]
    stopped = solve_path(far, seed, TOOL, until_failure=True)
    assert len(stopped.reports) == 1
    assert finish_path(stopped).reports == solve_path(far, seed, TOOL).reports


def test_paths_finished_together_are_each_as_if_finished_alone():
    targets = jm.forward_kinematics(_smooth_joint_path(30), TOOL)
    targets[:2, :3, 3] += [1.5, 0.0, 0.0]  # not even the first pose: their batches are solved when finishing
    other = jm.forward_kinematics(_smooth_joint_path(30), TOOL)
    other[10:13, :3, 3] += [1.5, 0.0, 0.0]
    seeds = _smooth_joint_path(30)[[0, 5, 9]]
    stopped = [solve_path(t, s, TOOL, until_failure=True) for t in (targets, other) for s in seeds]
    together = finish_paths(stopped)
    for alone, mine in zip((finish_path(s) for s in stopped), together):
        assert [(r.index, r.failure) for r in mine.reports] == [(r.index, r.failure) for r in alone.reports]
        np.testing.assert_allclose(mine.q, alone.q, atol=1e-10)  # batching changes only rounding


def test_joint_limit_is_named_when_it_blocks_the_target():
    q_true = jm.HOME_Q.copy()
    tight = jm.JointLimits(lower=np.r_[-np.inf, q_true[1] - 0.01, 0.33, -np.inf, -np.inf, -np.inf],
                           upper=np.r_[np.inf, q_true[1] + 0.01, 5.95, np.inf, np.inf, np.inf])
    q_target = q_true.copy()
    q_target[1] += 0.4  # joint 2 well past its (tightened) upper limit
    result = solve_path(jm.forward_kinematics(q_target, TOOL)[None], q_true, TOOL, tight)
    assert result.failures[0].failure is IKFailure.JOINT_LIMIT
    assert tight.lower[1] - 1e-12 <= result.q[0, 1] <= tight.upper[1] + 1e-12


def test_a_jump_between_neighbours_is_reported_as_a_flip():
    q_path = _smooth_joint_path(20)
    q_path[10:] += np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.2])  # joint 6 jumps by 1.2 rad mid-path
    targets = jm.forward_kinematics(q_path, TOOL)
    result = solve_path(targets, q_path[0], TOOL)
    assert [r.index for r in result.failures] == [10]
    assert result.failures[0].failure is IKFailure.JOINT_JUMP


def test_solve_paths_gives_what_solve_path_gives_seed_by_seed():
    # A stroke over the sim head with seeds spread over the joint ranges: most fail early, some
    # reach the whole stroke; one batch must report each exactly as its own solve would.
    from common.jaco.inverse_kinematics import solve_paths
    from services.trajectory.stroke_plan import fallback_seeds

    limits, settings, tool = jm.JointLimits(), IKSettings(), jm.comb_tool()
    start = jm.forward_kinematics(jm.HOME_Q, tool)
    targets = np.repeat(start[None], 30, axis=0)
    targets[:, :3, 3] += np.linspace(0.0, 0.12, 30)[:, None] * np.array([0.0, 1.0, -0.3])
    seeds = fallback_seeds(10, limits)
    one_by_one = [solve_path(targets, s, tool, limits, settings, until_failure=True) for s in seeds]
    together = solve_paths(targets, seeds, tool, limits, settings)
    assert {r.reachable for r in one_by_one} == {True, False}, "the case has both outcomes"
    for a, b in zip(one_by_one, together):
        assert [(r.index, r.failure) for r in a.reports] == [(r.index, r.failure) for r in b.reports]
        np.testing.assert_allclose(b.q, a.q, atol=1e-10)
        assert finish_path(b).reachable == finish_path(a).reachable


def test_paths_of_their_own_solved_together_are_each_as_if_solved_alone():
    # Different paths (lengths too) from different seeds in one problem, as a planner's branches:
    # reachable, unreachable mid-path and unreachable from the first pose.
    from common.jaco.inverse_kinematics import solve_paths

    smooth = jm.forward_kinematics(_smooth_joint_path(30), TOOL)
    mid = smooth.copy()
    mid[10:13, :3, 3] += [1.5, 0.0, 0.0]
    far = smooth[:12].copy()
    far[:2, :3, 3] += [1.5, 0.0, 0.0]
    flip = jm.forward_kinematics(_smooth_joint_path(20) + np.r_[0, 0, 0, 0, 0, 1.2] * (np.arange(20) >= 10)[:, None], TOOL)
    paths, seeds = [smooth, mid, far, flip], _smooth_joint_path(30)[[0, 3, 6, 0]]
    for until_failure in (True, False):
        together = solve_paths(paths, seeds, TOOL, LIMITS, IKSettings(), until_failure=until_failure)
        alone = [solve_path(t, s, TOOL, LIMITS, IKSettings(), until_failure=until_failure) for t, s in zip(paths, seeds)]
        assert [r.reachable for r in alone] == [True, False, False, False]
        for a, b in zip(alone, together):
            assert [(r.index, r.failure) for r in a.reports] == [(r.index, r.failure) for r in b.reports]
            np.testing.assert_allclose(b.q, a.q, atol=1e-10)
