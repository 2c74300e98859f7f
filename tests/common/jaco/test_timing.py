"""Timing: every sample within the joint and comb limits, on the path, at rest at both ends."""

from __future__ import annotations

import numpy as np
import pytest

from common.jaco import model as jm
from common.jaco.bspline import CubicBSpline
from common.jaco.inverse_kinematics import solve_path
from common.jaco.limits import SafetyLimits, validate
from common.jaco.timing import TimingSettings, join_pieces, sample_profile, time_piece, time_trajectory

TOOL = jm.comb_tool()
LIMITS = jm.JointLimits()


def _line_poses(length_m: float = 0.15, n: int = 100) -> np.ndarray:
    """Comb poses along a straight line from the HOME comb pose, teeth fixed."""
    start = jm.forward_kinematics(jm.HOME_Q, TOOL)
    poses = np.repeat(start[None], n, axis=0)
    poses[:, :3, 3] += np.linspace(0.0, length_m, n)[:, None] * start[:3, 1]  # along tool y, the sweep
    return poses


@pytest.fixture(scope="module")
def stroke():
    targets = _line_poses()
    ik = solve_path(targets, jm.HOME_Q, TOOL)
    assert ik.reachable
    settings = TimingSettings(comb_speed_m_s=0.06)
    lift = np.array([jm.HOME_Q + [0.3, -0.1, 0.1, 0.2, 0.0, -0.3], ik.q[0]])  # a joint-space transit first
    return targets, ik.q, lift, settings, time_trajectory([lift, ik.q], TOOL, LIMITS, settings)


def test_every_sample_is_within_the_joint_limits(stroke):
    *_, trajectory = stroke
    dt = trajectory.times[1]
    assert np.all(np.abs(trajectory.dq) <= LIMITS.velocity * (1 + 1e-9))
    assert np.all(np.abs(trajectory.ddq) <= LIMITS.acceleration * (1 + 1e-9))
    jerk = np.abs(np.diff(trajectory.q, 3, axis=0)) / dt**3
    assert np.all(jerk <= LIMITS.jerk * (1 + 1e-6))
    np.testing.assert_allclose(trajectory.times, np.arange(len(trajectory.q)) * 0.01, atol=1e-12)


def test_the_comb_keeps_its_speed_limit_and_the_validator_agrees(stroke):
    _, _, lift, settings, trajectory = stroke
    tips = trajectory.comb_poses[:, :3, 3]
    speed = np.linalg.norm(np.diff(tips, axis=0), axis=1) / 0.01
    assert speed.max() <= settings.comb_speed_m_s * (1 + 1e-9)
    assert trajectory.peak_comb_speed == pytest.approx(speed.max())
    safety = SafetyLimits(workspace_min=tips.min(0) - 0.01, workspace_max=tips.max(0) + 0.01, comb_speed_m_s=0.06)
    assert validate(trajectory.times, trajectory.q, TOOL, safety, q_current=lift[0]) == []


def test_starts_and_ends_at_rest_on_the_waypoints_and_follows_the_line(stroke):
    targets, q_path, lift, _, trajectory = stroke
    np.testing.assert_allclose(trajectory.q[0], lift[0], atol=1e-12)
    np.testing.assert_allclose(trajectory.q[-1], q_path[-1], atol=1e-9)
    np.testing.assert_allclose(trajectory.dq[[0, -1]], 0.0, atol=1e-12)
    # Once at the start of the line, the comb stays on it (the spline smooths the IK path by < 0.5 mm).
    tips = trajectory.comb_poses[:, :3, 3]
    on_line = np.flatnonzero(np.linalg.norm(tips - targets[0, :3, 3], axis=1) < 1e-9)[0]
    direction = targets[-1, :3, 3] - targets[0, :3, 3]
    direction /= np.linalg.norm(direction)
    offsets = tips[on_line:] - targets[0, :3, 3]
    off_line = np.linalg.norm(offsets - (offsets @ direction)[:, None] * direction, axis=1)
    assert off_line.max() < 5e-4


def test_the_comb_cruises_rather_than_stopping_and_going(stroke):
    targets, *_, trajectory = stroke
    tips = trajectory.comb_poses[:, :3, 3]
    tips = tips[np.flatnonzero(np.linalg.norm(tips - targets[0, :3, 3], axis=1) < 1e-9)[0] :]  # the line only
    along = (tips - targets[0, :3, 3]) @ (targets[-1, :3, 3] - targets[0, :3, 3]) / 0.15
    speed = np.linalg.norm(np.diff(tips, axis=0), axis=1) / 0.01
    middle = (along[1:] > 0.04) & (along[1:] < 0.11)  # the middle 7 cm of the 15 cm line
    assert speed[middle].min() > 0.8 * speed[middle].max()
    assert speed[middle].mean() > 0.5 * 0.06


def test_bspline_derivative_bounds_hold_on_a_fine_grid():
    rng = np.random.default_rng(5)
    control = np.cumsum(rng.normal(0, 0.01, (30, 6)), axis=0)
    spline = CubicBSpline(control, 0.005)
    d1, d2, d3 = spline.derivative_bounds()
    u = np.linspace(0, spline.length, 20001)
    for order, bound in ((1, d1), (2, d2), (3, d3)):
        assert np.all(np.abs(spline(u, order)) <= bound * (1 + 1e-9))
    np.testing.assert_allclose(spline(np.array([0.0, spline.length])), control[[0, -1]], atol=1e-12)
    numeric = np.gradient(spline(u), u, axis=0)
    np.testing.assert_allclose(numeric[1:-1], spline(u, 1)[1:-1], atol=1e-3 * np.abs(d1).max())


def test_settings_refuse_a_comb_speed_over_the_hard_cap():
    with pytest.raises(ValueError):
        TimingSettings(comb_speed_m_s=0.2)



def test_a_transit_is_not_held_back_by_the_spot_where_the_comb_barely_moves():
    """HOME to a configuration beside the head (from the click study): joint 1 turns ~3 rad while
    the comb passes close to the base axis. With the path measured in comb metres q(u) bent hard
    there and the move took 58 s; the comb speed alone needs 16 s, the joints' speed 5 s."""
    q = np.array([jm.HOME_Q, np.radians([102.0, 242.0, 41.0, 319.0, -93.0, 96.0])])
    trajectory = time_trajectory([q], TOOL, LIMITS, TimingSettings(comb_speed_m_s=0.05))
    tips = trajectory.comb_poses[:, :3, 3]
    lower = max(np.sum(np.linalg.norm(np.diff(tips, axis=0), axis=1)) / 0.05, np.max(np.abs(q[1] - q[0]) / LIMITS.velocity))
    # One bound on the path speed for the whole piece took 36.5 s (2.2x); the path parameter's
    # compression where the joints allow more (timing.time_piece) brought it to 20.0 s (1.23x).
    assert lower <= trajectory.duration < 1.4 * lower
    loose = SafetyLimits(workspace_min=np.full(3, -5.0), workspace_max=np.full(3, 5.0), comb_speed_m_s=0.05)
    assert validate(trajectory.times, trajectory.q, TOOL, loose) == []


def test_profiles_sampled_in_numpy_agree_with_ruckig():
    import ruckig

    rng = np.random.default_rng(11)
    for _ in range(20):
        params = ruckig.InputParameter(1)
        params.current_position, params.target_position = [0.0], [rng.uniform(0.001, 2.0)]
        params.max_velocity, params.max_acceleration, params.max_jerk = [rng.uniform(0.01, 1)], [rng.uniform(0.01, 2)], [rng.uniform(0.01, 5)]
        profile = ruckig.Trajectory(1)
        ruckig.Ruckig(1).calculate(params, profile)
        times = np.minimum(np.arange(int(np.ceil(profile.duration / 0.01)) + 1) * 0.01, profile.duration)
        expected = np.array([[state[0] for state in profile.at_time(t)] for t in times]).T
        np.testing.assert_allclose(np.array(sample_profile(profile, times)), expected, atol=1e-12)


def test_pieces_timed_apart_and_joined_are_the_trajectory(stroke):
    _, q_path, lift, settings, trajectory = stroke
    joined = join_pieces([time_piece(lift, TOOL, LIMITS, settings), time_piece(q_path, TOOL, LIMITS, settings)], settings.control_rate_hz)
    for name in ("times", "q", "dq", "ddq", "comb_poses", "peak_joint_speed"):
        np.testing.assert_array_equal(getattr(joined, name), getattr(trajectory, name))
    assert joined.duration == trajectory.duration and joined.peak_comb_speed == trajectory.peak_comb_speed


def test_the_fastest_budget_split_is_kept_within_every_limit(monkeypatch):
    """A bending joint path (the wrist turning along the stroke) cruises on the budget split that
    lets it go fastest, faster than the even split, and every sample stays within the limits."""
    import common.jaco.timing as timing

    bend = np.array([jm.HOME_Q + [0.0, 0.0, 0.0, 0.6 * np.sin(x), 0.4 * np.cos(x), 0.8 * x] for x in np.linspace(0, 3, 40)])
    # At 5 mm control points (the default until 25 Dec; at 10 mm this path's splits tie).
    settings = TimingSettings(comb_speed_m_s=0.05, spline_step_m=0.005)
    monkeypatch.setattr(timing, "PHASE_PLANE_TRIES", ())  # Ruckig's profiles alone
    best = time_piece(bend, TOOL, LIMITS, settings)
    monkeypatch.setattr(timing, "BUDGET_SPLITS", timing.BUDGET_SPLITS[:1])
    even = time_piece(bend, TOOL, LIMITS, settings)
    assert len(best[0]) < len(even[0])  # 9.88 s against 10.34 s on 25 Dec
    q, dq, ddq = best[0], best[1], best[2]
    assert np.all(np.abs(dq) <= LIMITS.velocity * (1 + 1e-9)) and np.all(np.abs(ddq) <= LIMITS.acceleration * (1 + 1e-9))
    assert np.all(np.abs(np.diff(q, 3, axis=0)) / 0.01**3 <= LIMITS.jerk * (1 + 1e-6))
