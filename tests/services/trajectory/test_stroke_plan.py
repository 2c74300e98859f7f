"""The whole pipeline on the default scene: pixel path -> validated trajectory, or an honest refusal."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.trajectory import RIGHT_SIDE_STROKE
from common.jaco import model as jm
from common.jaco.inverse_kinematics import IKFailure
from common.jaco.limits import BodyKeepOut, HeadKeepOut, SafetyLimits, ViolationKind, validate, workspace_around
from common.jaco.timing import time_trajectory
from services.trajectory.ready import ReadyCache, ready_configuration
from services.trajectory.stroke_plan import PlannerSettings, fallback_seeds, plan_stroke
from sim_world import sphere_scene as hs


def _request(centre: np.ndarray = hs.HEAD_CENTRE_M):
    T_base_cam = hs.camera_pose("right", centre)
    depth = hs.render_sphere_depth(T_base_cam, centre=centre)
    pixels = hs.project(hs.arc_on_sphere(*RIGHT_SIDE_STROKE, 100, centre=centre), T_base_cam)
    return pixels, depth, hs.KINECT_K, T_base_cam, hs.sphere_hair_plane(depth)


SAFETY = SafetyLimits(
    workspace_min=workspace_around(hs.HEAD_CENTRE_M, 0.4)[0],
    workspace_max=workspace_around(hs.HEAD_CENTRE_M, 0.4)[1],
    head=HeadKeepOut(hs.HEAD_CENTRE_M, hs.HEAD_RADIUS_M, 0.015),
)


@pytest.fixture(scope="module")
def from_home():
    return plan_stroke(*_request(), jm.HOME_Q, SAFETY)


def test_a_side_stroke_from_home_is_planned_validated_and_follows_the_hair(from_home):
    plan = from_home
    assert plan.ok, [str(v) for v in plan.violations]
    trajectory = plan.trajectory
    np.testing.assert_allclose(trajectory.q[0], jm.HOME_Q, atol=1e-12)
    # No flips: between two 10 ms samples no joint moves farther than its speed limit allows.
    assert np.all(np.abs(np.diff(trajectory.q, axis=0)) <= jm.JointLimits().velocity * 0.01 + 1e-12)
    # Every stroke target is met by the sampled comb within 1 mm, but for the rounded corners where
    # the comb enters and leaves the hair without stopping: there it passes within 5 mm, above.
    tips = trajectory.comb_poses[:, :3, 3]
    stroke = plan.comb.poses[plan.comb.stroke]
    targets, outward = stroke[:, :3, 3], -stroke[:, :3, 2]
    gaps = np.linalg.norm(targets[:, None] - tips[None], axis=2)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(targets, axis=0), axis=1))])
    inner = (arc > 0.01) & (arc < arc[-1] - 0.01)
    assert gaps.min(axis=1)[inner].max() < 1e-3 and gaps.min(axis=1).max() < 5e-3
    above = np.einsum("ij,ij->i", tips[gaps.argmin(axis=1)] - targets, outward)
    assert above[~inner].min() > -1e-3, "the corners are cut above the hair, never deeper"
    assert above[:3].min() > 1e-3 and above[-3:].min() > 1e-3, "the comb does not stop at the stroke's ends"
    assert trajectory.peak_comb_speed <= PlannerSettings().timing.comb_speed_m_s * (1 + 1e-9)


def test_planning_again_from_the_approach_needs_no_transit(from_home):
    q_start = from_home.ik.q[0]
    plan = plan_stroke(*_request(), q_start, SAFETY)
    assert plan.ok
    np.testing.assert_allclose(plan.ik.q, from_home.ik.q, atol=1e-3)  # same branch, same solutions
    assert plan.trajectory.duration < from_home.trajectory.duration


def test_a_head_out_of_reach_is_refused_with_a_report():
    far = np.array([1.6, 0.0, 0.35])
    plan = plan_stroke(*_request(far), jm.HOME_Q, SAFETY)
    assert not plan.ok and plan.trajectory is None
    assert len(plan.ik.failures) == len(plan.comb.poses)
    assert all(r.failure in (IKFailure.POSITION, IKFailure.JOINT_LIMIT) for r in plan.ik.failures)


def test_when_the_straight_transit_is_refused_the_arm_goes_through_the_ready_pose():
    # Down the right side of the face, seen from the front: from HOME the straight joint move
    # crosses the head and leaves the box.
    T_base_cam = hs.camera_pose("front")
    depth = hs.render_sphere_depth(T_base_cam)
    pixels = hs.project(hs.arc_on_sphere((0.6, -0.5, 0.4), (0.7, -0.6, -0.2), 100), T_base_cam)
    plane = hs.sphere_hair_plane(depth)
    settings = PlannerSettings()
    plan = plan_stroke(pixels, depth, hs.KINECT_K, T_base_cam, plane, jm.HOME_Q, SAFETY, settings)
    assert plan.ok, [str(v) for v in plan.violations]
    q, stroke = plan.ik.q, plan.comb.stroke
    straight = time_trajectory([np.array([jm.HOME_Q, q[0]]), q[: stroke.start + 1], q[stroke], q[stroke.stop - 1 :]],
                               settings.tool, settings.joints, settings.timing)
    refused = {v.kind for v in validate(straight.times, straight.q, settings.tool, SAFETY, jm.HOME_Q)}
    assert {ViolationKind.WORKSPACE, ViolationKind.HEAD_KEEP_OUT} <= refused
    seeds = np.vstack([jm.HOME_Q, fallback_seeds(settings.fallback_seeds, settings.joints)])
    ready = ready_configuration(plane.in_base(T_base_cam)[1], jm.HOME_Q, SAFETY, seeds, settings.tool, settings.ik, settings.timing)
    at_ready = np.flatnonzero(np.max(np.abs(plan.trajectory.q - ready), axis=1) < 1e-9)
    assert at_ready.size and np.all(np.abs(plan.trajectory.dq[at_ready]) < 1e-12)  # it stops there, on the way
    assert at_ready[0] < np.argmin(np.max(np.abs(plan.trajectory.q - q[0]), axis=1))


def _front_arc(start, end):
    """A request along an arc on the front of the sphere head, from `start` to `end` (directions)."""
    T_base_cam = hs.camera_pose("front")
    depth = hs.render_sphere_depth(T_base_cam)
    return hs.project(hs.arc_on_sphere(start, end, 100), T_base_cam), depth, hs.KINECT_K, T_base_cam, hs.sphere_hair_plane(depth)


def _front_request():
    return _front_arc((0.6, -0.5, 0.4), (0.7, -0.6, -0.2))


# The first branch that passes, as the can-start region's probes plan: the tests of the order in
# which branches and transits are tried count what the planner did until then.
FIRST_PASS = PlannerSettings(more_branches=0)


def test_a_shared_ready_cache_gives_the_same_plan_without_searching_again():
    fresh = plan_stroke(*_front_request(), jm.HOME_Q, SAFETY, FIRST_PASS)
    cache = ReadyCache()
    first = plan_stroke(*_front_request(), jm.HOME_Q, SAFETY, FIRST_PASS, ready=cache)
    again = plan_stroke(*_front_request(), jm.HOME_Q, SAFETY, FIRST_PASS, ready=cache)
    assert fresh.ok and first.ok and again.ok and cache.computed == 1
    np.testing.assert_array_equal(again.trajectory.q, fresh.trajectory.q)
    assert again.profile.won == fresh.profile.won == "branch 1, via ready"
    # Where the time went: every stage that ran is there, nested ones counted once.
    assert {"comb_poses", "ik", "timing", "validate"} <= set(again.profile.ms)
    # The straight transit crosses the head: the screen refuses it untimed; only the way through
    # the ready pose is timed and validated.
    assert again.profile.calls["screen"] == 3 and again.profile.calls["validate"] == 1
    assert all(ms >= 0 for ms in again.profile.ms.values()) and all(ms >= 0 for ms in again.profile.cpu_ms.values())
    assert "via ready" in again.profile.summary()


def test_a_branch_whose_stroke_fails_a_per_sample_check_gets_no_second_transit():
    # Without a torso, branch 1 is tried straight (refused: the transit) and then through the ready
    # pose (ok). A small torso keep-out that the links cross while combing (not on the way there)
    # fails every trajectory through that branch, so the planner goes on to the next branch.
    assert plan_stroke(*_front_request(), jm.HOME_Q, SAFETY).profile.attempts[:2] == [
        "branch 1, straight: head_keep_out+workspace (untimed)", "branch 1, via ready: ok"]
    body = BodyKeepOut(np.array([0.35, 0.214, 0.289]), 0.02, 0.02)
    with_body = SafetyLimits(workspace_min=SAFETY.workspace_min, workspace_max=SAFETY.workspace_max, head=SAFETY.head, body=body)
    plan = plan_stroke(*_front_request(), jm.HOME_Q, with_body)
    first = [a for a in plan.profile.attempts if a.startswith("branch 1,")]
    assert len(first) == 1 and "body_keep_out" in first[0] and first[0].endswith("(in the stroke, untimed)")
    assert plan.ok or plan.profile.calls.get("timing", 0) == 0  # a refused stroke: nothing was timed
    if plan.ok:
        assert validate(plan.trajectory.times, plan.trajectory.q, PlannerSettings().tool, with_body, jm.HOME_Q) == []
    else:
        assert ViolationKind.BODY_KEEP_OUT in {v.kind for v in plan.violations}


def test_a_branch_that_won_on_this_side_is_tried_before_the_ready_configuration():
    cache = ReadyCache()
    first = plan_stroke(*_front_request(), jm.HOME_Q, SAFETY, FIRST_PASS, ready=cache)
    assert first.ok and "ready: offered" in first.profile.ik_log  # not reached from HOME: remembered
    nearby = _front_arc((0.5, -0.5, 0.5), (0.7, -0.6, 0.0))
    second = plan_stroke(*nearby, jm.HOME_Q, SAFETY, FIRST_PASS, ready=cache)
    assert second.ok and second.profile.ik_log[-1] == "remembered: offered", second.profile.ik_log
    alone = plan_stroke(*nearby, jm.HOME_Q, SAFETY, FIRST_PASS)
    assert "remembered" not in " ".join(alone.profile.ik_log)
    np.testing.assert_allclose(second.ik.q, alone.ik.q, atol=1e-5)  # here the same branch either way


def test_of_the_branches_that_pass_the_fastest_plan_is_kept():
    # A stroke on the front of the head, then one lower down from where the first left the arm:
    # the first branch that passes is not the quickest to reach from there.
    before = plan_stroke(*_front_request(), jm.HOME_Q, SAFETY)
    assert before.ok
    after = _front_arc((0.3, -0.7, 0.5), (0.4, -0.9, 0.0))
    q_start = before.trajectory.q[-1]
    first = plan_stroke(*after, q_start, SAFETY, FIRST_PASS)
    fastest = plan_stroke(*after, q_start, SAFETY, PlannerSettings(more_branches=2))
    assert first.ok and fastest.ok
    # 24.7 -> 22.3 s when written; 22.05 -> 21.93 s once the timing came near each branch's own
    # optimum (phase_plane.refined_law), which evened the branches out here.
    assert fastest.trajectory.duration < first.trajectory.duration
    assert fastest.profile.won != first.profile.won and fastest.profile.branches > first.profile.branches
    assert validate(fastest.trajectory.times, fastest.trajectory.q, PlannerSettings().tool, SAFETY, q_start) == []
    # Never slower than the first that passes, whatever it is.
    for more in (1, 4):
        assert plan_stroke(*after, q_start, SAFETY, PlannerSettings(more_branches=more)).trajectory.duration <= first.trajectory.duration


def test_only_tilts_that_keep_the_comb_as_far_from_the_skull_are_tried():
    """A comb on the side of the head whose teeth point along the hair plane's normal, not the
    scalp's: tilting it towards the scalp's normal lifts its low end, the other way lowers it."""
    from common.jaco.limits import SkullKeepOut
    from services.trajectory.comb_poses import CombPoses, tilted
    from services.trajectory.stroke_plan import safe_turns

    centre = np.zeros(3)
    skull = SkullKeepOut(centre)
    safety = SafetyLimits(workspace_min=-np.ones(3), workspace_max=np.ones(3), skull=skull)
    # Over the head's left side (+y), high up: the scalp's normal leans up, the teeth point along -y.
    poses = np.tile(np.eye(4), (5, 1, 1))
    R = np.column_stack([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, -1.0, 0.0]])  # x +x, y (stroke) -z, z (teeth) -y
    for k, height in enumerate(np.linspace(0.07, 0.05, 5)):
        poses[k, :3, :3] = R
        poses[k, :3, 3] = [0.0, 0.072, height]
    comb = CombPoses(poses, slice(0, 5), poses[:, :3, 3], np.zeros(5, bool))
    kept = safe_turns(comb, (0.26, -0.26), safety)
    assert len(kept) == 1, "one way lifts the comb's low end off the scalp, the other lowers it"
    deepest = lambda p: float(np.max(skull.comb_intrusion(p)))  # noqa: E731
    assert deepest(tilted(poses, kept[0])) <= deepest(poses) + 0.001 < deepest(tilted(poses, -kept[0]))
    assert safe_turns(comb, (0.26,), SafetyLimits(workspace_min=-np.ones(3), workspace_max=np.ones(3))) == (0.26,)


def test_turning_the_comb_about_its_teeth_reaches_strokes_the_ideal_and_tilted_poses_do_not():
    """The default scene's left view (the person still), its region probes every 60 px, planned
    from HOME: more pass with the comb free to turn about its teeth (when it is turned on), and those that won that way
    sweep the path with the teeth as the ideal pose has them."""
    from dataclasses import replace

    from common.hair_plane import fit_hair_plane, hair_points
    from common.jaco.safety_settings import SafetySettings
    from services.planner.frame_planner import DepthView, FramePlanner
    from services.planner.start_grid import probe_paths
    from services.trajectory.comb_poses import StrokeGeometry, comb_poses
    from studies.click_study import render_views

    safety = SafetySettings()
    limits = safety.limits(0.05)
    frame = render_views("medium-wavy", 0, tuple(safety.head_centre), ("left",))["left"]
    plane = fit_hair_plane(hair_points(frame.hair_mask, frame.depth_mm, frame.K, 0.001))
    planner = FramePlanner(frame.rgb, frame.hair_mask, DepthView(frame.depth_mm.astype(np.float32) * 0.001, frame.K))
    _, paths = probe_paths(planner, 60)
    fixed = PlannerSettings(geometry=StrokeGeometry(comb_depth_m=safety.comb_depth_m), shortest_stroke_m=0.0)  # whole strokes
    free = replace(fixed, yaws_rad=(0.35, -0.35))  # off by default (PlannerSettings.yaws_rad)
    plans = [(plan_stroke(p, frame.depth_mm, frame.K, frame.T_base_cam, plane, jm.HOME_Q, limits, fixed),
              plan_stroke(p, frame.depth_mm, frame.K, frame.T_base_cam, plane, jm.HOME_Q, limits, free)) for p in paths]
    assert all(b.ok for a, b in plans if a.ok), "the freedom is tried only once the other poses failed"
    gained = [(p, b) for p, (a, b) in zip(paths, plans) if b.ok and not a.ok]
    assert len(gained) >= 2, [(a.ok, b.ok) for a, b in plans]
    for pixels, plan in gained:
        ideal = comb_poses(pixels, frame.depth_mm, frame.K, frame.T_base_cam, plane, free.geometry, limits.skull).poses
        teeth = np.einsum("ij,ij->i", plan.comb.poses[:, :3, 2], ideal[:, :3, 2])
        row = np.abs(np.einsum("ij,ij->i", plan.comb.poses[:, :3, 1], ideal[:, :3, 1]))
        assert teeth.min() > 1 - 1e-9 and np.allclose(row, np.cos(0.35), atol=1e-6)


def test_a_stroke_whose_end_fails_is_cut_short_of_it_and_shown_as_cut():
    """The side stroke (9 cm, descending) with a face keep-out whose top lies where its last part
    begins: the whole path fails, so the plan is of its first part, above the keep-out; a refusal
    with cuts off or when what is left would be too short."""
    from dataclasses import replace

    from common.jaco.limits import FaceKeepOut
    from services.trajectory.preview_desk import _cut_words

    arc = hs.arc_on_sphere(*RIGHT_SIDE_STROKE, 100)
    top = arc[80, 2] - hs.HEAD_CENTRE_M[2]
    face = FaceKeepOut(hs.HEAD_CENTRE_M, half_angle_deg=100.0, top_m=top)
    limits = replace(SAFETY, face=face)

    def plan(shortest_m: float):
        return plan_stroke(*_request(), jm.HOME_Q, limits, PlannerSettings(shortest_stroke_m=shortest_m))

    whole, cut = plan(0.0), plan(0.04)
    assert not whole.ok and ViolationKind.FACE_KEEP_OUT in {v.kind for v in whole.violations}
    assert cut.ok, [str(v) for v in cut.violations]
    kept = len(cut.comb.surface_points)
    assert 50 <= kept < 80, kept  # cut before the keep-out, yet most of what lies above it is combed
    same = kept - PlannerSettings().geometry.smoothing_points  # the smoothing sees the new end
    np.testing.assert_allclose(cut.comb.surface_points[:same], whole.comb.surface_points[:same], atol=1e-9)
    assert not np.any(face.comb_intrusion(cut.trajectory.comb_poses) > 0)
    assert [a for a in cut.profile.attempts if a.startswith("cut to")] and not cut.whole.ok
    assert len(cut.whole.comb.surface_points) == len(whole.comb.surface_points)
    assert _cut_words(cut).startswith("a shorter stroke: ") and "over the face" in _cut_words(cut)
    assert _cut_words(whole) == ""
    short = plan(0.08)  # what is left above it is shorter than that: the whole path's refusal
    assert not short.ok and len(short.comb.surface_points) == len(whole.comb.surface_points)


def test_a_stroke_whose_retreat_fails_is_cut_so_that_it_lifts_out_sooner_and_one_whose_approach_fails_is_not():
    from dataclasses import replace

    from common.jaco.inverse_kinematics import PoseReport
    from services.trajectory.stroke_plan import _cut

    plan = plan_stroke(*_request(), jm.HOME_Q, SAFETY)
    assert plan.ok
    stroke, settings = plan.comb.stroke, PlannerSettings()

    def failing_at(index: int):
        reports = tuple(PoseReport(k, 0.0, 0.0, IKFailure.JOINT_LIMIT if k >= index else None) for k in range(len(plan.ik.q)))
        return replace(plan, ik=replace(plan.ik, reports=reports))

    surface = plan.comb.surface_points
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(surface, axis=0), axis=1))])
    # Past a joint's limit only at the retreat's top: the stroke ends about 1 cm of hair before its end.
    keep = _cut(failing_at(len(plan.ik.q) - 1), settings, SAFETY, 0.01)
    assert keep is not None and 0.01 <= arc[-1] - arc[keep - 1] < 0.012, (keep, arc[-1] - arc[keep - 1])
    assert _cut(failing_at(stroke.start - 1), settings, SAFETY, 0.01) is None  # in the approach
