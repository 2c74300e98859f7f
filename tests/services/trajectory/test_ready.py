"""The ready configuration: the pose beside each side of the head, reached by a validated move."""

from __future__ import annotations

import numpy as np
import pytest

from common.jaco import model as jm
from common.jaco.limits import HeadKeepOut, SafetyLimits, validate, workspace_around
from common.jaco.timing import TimingSettings, time_trajectory
from services.trajectory.comb_poses import turned_half
from services.trajectory.ready import ReadyCache, ready_configuration, ready_pose
from services.trajectory.stroke_plan import PlannerSettings, fallback_seeds
from sim_world import sphere_scene as hs

HEAD = HeadKeepOut(hs.HEAD_CENTRE_M, hs.HEAD_RADIUS_M, 0.015)
SAFETY = SafetyLimits(workspace_min=workspace_around(hs.HEAD_CENTRE_M, 0.4)[0],
                      workspace_max=workspace_around(hs.HEAD_CENTRE_M, 0.4)[1], head=HEAD)
SETTINGS = PlannerSettings()
SEEDS = np.vstack([jm.HOME_Q, fallback_seeds(SETTINGS.fallback_seeds, SETTINGS.joints)])


@pytest.mark.parametrize("outward", [(0.0, 1.0, 0.0), (0.3, -0.9, 0.1), (0.0, 0.0, 1.0)])
def test_the_ready_pose_faces_the_head_and_sweeps_down(outward):
    pose = ready_pose(HEAD, np.array(outward), 0.1)
    n = np.array(outward) / np.linalg.norm(outward)
    R = pose[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R[:, 2], -n, atol=1e-12)  # teeth toward the head
    np.testing.assert_allclose(pose[:3, 3], HEAD.centre + (HEAD.radius_m + 0.1) * n, atol=1e-12)
    if abs(n[2]) < 0.9:
        assert R[2, 1] < -0.3  # the sweep goes down the side of the head
    else:
        assert R[0, 1] < -0.9  # on top of the head it goes toward the back


@pytest.mark.parametrize("view", ["left", "right", "front"])
def test_the_ready_configuration_reaches_its_pose_by_a_valid_move_from_home(view):
    dx, dy = hs.VIEW_DIRECTIONS[view]
    outward = np.array([dx, dy, 0.15])
    q = ready_configuration(outward, jm.HOME_Q, SAFETY, SEEDS, SETTINGS.tool, SETTINGS.ik, SETTINGS.timing)
    assert q is not None
    reached = jm.forward_kinematics(q, SETTINGS.tool)
    # It holds the ready pose at one of the standoffs tried, in either of the comb's symmetric frames.
    errors = []
    for standoff in (0.12, 0.06):
        pose = ready_pose(HEAD, outward, standoff)
        for target in (pose, turned_half(pose)):
            errors.append(np.linalg.norm(reached[:3, 3] - target[:3, 3]) + np.linalg.norm(jm.rotation_error(target[:3, :3], reached[:3, :3])))
    assert min(errors) < 2e-3
    move = time_trajectory([np.array([jm.HOME_Q, q])], SETTINGS.tool, SETTINGS.joints, SETTINGS.timing)
    assert validate(move.times, move.q, SETTINGS.tool, SAFETY, jm.HOME_Q) == []


def test_no_ready_configuration_without_a_head_or_out_of_reach():
    outward = np.array([0.0, 1.0, 0.0])
    no_head = SafetyLimits(workspace_min=SAFETY.workspace_min, workspace_max=SAFETY.workspace_max)
    assert ready_configuration(outward, jm.HOME_Q, no_head, SEEDS, SETTINGS.tool, SETTINGS.ik, SETTINGS.timing) is None
    far = HeadKeepOut(np.array([1.6, 0.0, 0.35]), hs.HEAD_RADIUS_M, 0.015)
    box = workspace_around(far.centre, 0.4)
    out_of_reach = SafetyLimits(workspace_min=box[0], workspace_max=box[1], head=far)
    assert ready_configuration(outward, jm.HOME_Q, out_of_reach, SEEDS, SETTINGS.tool, SETTINGS.ik, SETTINGS.timing) is None


def test_the_cache_answers_nearby_normals_and_searches_for_new_ones():
    cache = ReadyCache(max_angle_rad=np.radians(5.0))
    outward = np.array([0.0, 1.0, 0.15])
    args = (SAFETY, SEEDS[1:], SETTINGS.tool, SETTINGS.ik, SETTINGS.timing)
    first = cache.configuration(outward, jm.HOME_Q, *args)
    np.testing.assert_array_equal(first, ready_configuration(outward, jm.HOME_Q, *args[:1], SEEDS, *args[2:]))
    tilted = outward + np.array([0.0, 0.0, 0.03])  # ~2 degrees away: the same side of the head
    assert cache.configuration(tilted, jm.HOME_Q, *args) is first and cache.computed == 1
    other_side = np.array([0.0, -1.0, 0.15])
    assert not np.array_equal(cache.configuration(other_side, jm.HOME_Q, *args), first) and cache.computed == 2
    moved = jm.HOME_Q + 0.01  # the arm elsewhere: its move to the ready pose is another move
    cache.configuration(outward, moved, *args)
    assert cache.computed == 3
    slower = (SAFETY, SEEDS[1:], SETTINGS.tool, SETTINGS.ik, TimingSettings(comb_speed_m_s=0.03))
    cache.configuration(outward, jm.HOME_Q, *slower)
    assert cache.computed == 4


def test_the_cached_move_to_the_ready_pose_is_the_timed_move():
    cache = ReadyCache()
    q = cache.configuration(np.array([0.0, 1.0, 0.15]), jm.HOME_Q, SAFETY, SEEDS[1:], SETTINGS.tool, SETTINGS.ik, SETTINGS.timing)
    move = cache.move(jm.HOME_Q, q, SETTINGS.tool, SETTINGS.joints, SETTINGS.timing)
    assert cache.move(jm.HOME_Q, q, SETTINGS.tool, SETTINGS.joints, SETTINGS.timing) is move
    expected = time_trajectory([np.array([jm.HOME_Q, q])], SETTINGS.tool, SETTINGS.joints, SETTINGS.timing)
    np.testing.assert_array_equal(move[0], expected.q)


def test_remembered_wins_are_per_side_and_per_rest_position_newest_first():
    cache, side, other_side = ReadyCache(), np.array([0.0, -1.0, 0.0]), np.array([0.0, 1.0, 0.0])
    a, b = jm.HOME_Q + 0.5, jm.HOME_Q - 0.5
    cache.remember_win(side, jm.HOME_Q, a)
    cache.remember_win(side, jm.HOME_Q, b)
    cache.remember_win(side, jm.HOME_Q, a + 0.01)  # the same branch again: it replaces the older entry
    np.testing.assert_array_equal(np.array(cache.wins(side, jm.HOME_Q)), [a + 0.01, b])
    assert cache.wins(other_side, jm.HOME_Q) == () and cache.wins(side, jm.HOME_Q + 0.1) == ()
    assert len(cache.wins(side, jm.HOME_Q, most=1)) == 1
