"""The simulated arm: exact tracking within the limits, contact force from the world, strokes handed on."""

from __future__ import annotations

import numpy as np

from benchmarks import arm_strokes as bench_strokes
from common.jaco import model as jm
from services.arm_jaco.sim_arm import SimArm, WorldContact

from .conftest import TOOL, slow_move

JOINTS = jm.arm_capability()  # what the simulated arm itself can do


def test_a_validated_trajectory_is_followed_exactly_and_recorded():
    preview = slow_move()
    strokes = []
    clock = iter(np.arange(1000.0, 2000.0, 0.01))
    arm = SimArm(lambda T, t: 0.0, dt=0.01, clock=lambda: next(clock), on_stroke=strokes.append)
    arm.start_stroke()
    previous = jm.HOME_Q
    for q in preview.q:
        arm.command(q, (q - previous) / 0.01)  # the feed-forward the driver sends
        previous = q
        assert np.allclose(arm.read().q, q, atol=1e-12)
    executed = arm.end_stroke()
    assert strokes == [executed] and len(executed.poses) == len(preview.q)
    assert np.allclose(executed.poses, jm.forward_kinematics(preview.q, TOOL))
    assert np.all(np.diff(executed.times_s) > 0)
    assert arm.end_stroke() is None, "nothing is recorded between runs"


def test_a_jump_is_followed_only_as_fast_as_the_limits_allow_and_without_overshoot():
    arm = SimArm(lambda T, t: 0.0, dt=0.01)
    target = jm.HOME_Q + np.array([0.5, -0.5, 0.01, 0.5, 0.0, -0.2])
    positions, velocities = [], []
    arm.command(target, (target - jm.HOME_Q) / 0.01)  # the jump, as the driver would send it
    for _ in range(300):
        arm.command(target, np.zeros(6))  # then holding the target
        reading = arm.read()
        positions.append(reading.q)
        velocities.append(reading.dq)
    q, v = np.array(positions), np.array(velocities)
    assert np.all(np.abs(v) <= JOINTS.velocity * (1 + 1e-5))
    assert np.all(np.abs(np.diff(v, axis=0)) <= JOINTS.acceleration * 0.01 * (1 + 1e-5))
    assert np.allclose(q[-1], target, atol=1e-6), "it gets there"
    overshoot = np.max((q - target) * np.sign(target - jm.HOME_Q), axis=0)
    assert np.all(overshoot < 1e-4), overshoot


def test_the_world_pushes_back_on_a_comb_pressed_into_the_head(world):
    contact = WorldContact(world)
    poses = bench_strokes.press_poses(world.head_pose(0.0), world.head, depth_m=0.005)
    forces = np.array([contact(T, 0.0) for T in poses])
    assert forces[0] == 0.0, "6 cm above the scalp the comb touches nothing"
    assert np.all(np.diff(forces) >= -1e-9), "deeper is harder"
    assert 2.0 < forces[-2] < 5.0 < forces[-1], "hair pushes back gently; past the scalp beyond the default limit"
    far = jm.forward_kinematics(jm.HOME_Q, TOOL)
    assert contact(far, 0.0) == 0.0


def test_the_contact_is_skipped_only_where_the_comb_touches_nothing(world):
    """The sim skips the contact model where its head-and-neck bound says the comb is too far; the
    model itself must give 0 N at every such pose, and the bound must skip the arm's HOME."""
    contact = WorldContact(world)
    head, rng = world.head_pose(0.0), np.random.default_rng(3)
    # Half anywhere near the head, half 0-7 cm off its surface (head and neck), turned at random.
    surface = world.head.project_to_surface(rng.normal(0.0, 0.1, (1500, 3)) * [1.0, 1.0, 1.5])
    off = surface + world.head.normal(surface, scalp_only=True) * rng.uniform(0.0, 0.07, (1500, 1))
    places = np.concatenate([head[:3, 3] + rng.uniform(-0.35, 0.35, (1500, 3)), off @ head[:3, :3].T + head[:3, 3]])
    skipped = 0
    for place in places:
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = np.linalg.qr(rng.normal(size=(3, 3)))[0], place
        if not contact.touches(T, head):
            skipped += 1
            assert contact._model.force(T, head, contact._width_m).force_n == 0.0
    touching = [T for T in bench_strokes.press_poses(head, world.head, depth_m=0.005)[1:]]
    assert all(contact.touches(T, head) for T in touching), "poses on the hair are evaluated"
    assert skipped > 1000 and not contact.touches(jm.forward_kinematics(jm.HOME_Q, TOOL), head)


def test_an_executed_stroke_combs_the_arms_own_world_in_the_background():
    from services.arm_jaco.backend import ExecutedStroke
    from sim_world.settings import SimSettings, build_world
    from sim_world.strokes import surface_stroke, to_base

    world = build_world(SimSettings(motion=0.0))  # its own: combing changes the hair
    on_head = surface_stroke(world.head, world.style, np.array([0.0, 0.08, 0.05]), 0.08, 0.01)
    poses, times = to_base(on_head, world.head_pose(0.0))
    contact = WorldContact(world)
    middle = poses[len(poses) // 2]
    before = contact(middle, 0.0)
    worker = contact.comb(ExecutedStroke(poses, times, 0.06, 0.03))
    assert contact(middle, 0.0) == before, "until the combed hair is ready, the old contact model answers"
    worker.join(30)
    after = contact(middle, 0.0)
    assert before > 0.5 and after != before, "combed hair lies differently under the comb"


def test_every_part_of_the_head_lies_within_the_reach_the_sim_arm_assumes():
    """`HEAD_PARTS_REACH_M` bounds head.py's skull, face and ears (in the unit head): points just
    beyond it, away from the neck (bounded on its own), are outside the head. (At 0.14 m, 163 of
    ~18,000 such points are inside: the check can fail.)"""
    from sim_world.head import HEAD_PARTS_REACH_M, NECK_CAPSULE, Head

    directions = np.random.default_rng(1).normal(size=(20000, 3))
    points = directions / np.linalg.norm(directions, axis=1, keepdims=True) * (HEAD_PARTS_REACH_M + 1e-3)
    top, bottom, radius = (np.array(NECK_CAPSULE[0]), np.array(NECK_CAPSULE[1]), NECK_CAPSULE[2])
    along = np.clip((points - top) @ (bottom - top) / ((bottom - top) @ (bottom - top)), 0.0, 1.0)
    off_neck = np.linalg.norm(points - top - along[:, None] * (bottom - top), axis=1) > radius + 0.03
    assert off_neck.sum() > 15000 and np.all(Head().scalp_sdf(points[off_neck]) > 0)
