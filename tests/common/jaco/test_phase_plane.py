"""The phase-plane timing: optimal where it can be checked by hand, and within every limit where used."""

from __future__ import annotations

import numpy as np

from common.jaco import model as jm
from common.jaco import phase_plane
from common.jaco.timing import TimingSettings, path_spline, time_piece

TOOL = jm.comb_tool()
LIMITS = jm.JointLimits()
BEND = np.array([jm.HOME_Q + [0.0, 0.0, 0.0, 0.6 * np.sin(x), 0.4 * np.cos(x), 0.8 * x] for x in np.linspace(0, 3, 40)])
WAVE = np.array([jm.HOME_Q + [0.0, 0.0, 0.0, 0.3 * np.sin(2 * x), 0.4 * np.cos(x), 0.8 * x] for x in np.linspace(0, 3, 40)])


def _assert_within_limits(q: np.ndarray, comb: np.ndarray, comb_limit: float) -> None:
    """Every sample's speed, acceleration and jerk, from rest to rest, and the comb's speed: the
    validator's finite differences, written out here rather than taken from the module."""
    padded = np.vstack([np.repeat(q[:1], 3, axis=0), q, np.repeat(q[-1:], 3, axis=0)])
    for order, limit in ((1, LIMITS.velocity), (2, LIMITS.acceleration), (3, LIMITS.jerk)):
        assert np.all(np.abs(np.diff(padded, order, axis=0)) / 0.01**order <= limit * (1 + 1e-9))
    assert np.max(np.linalg.norm(np.diff(comb, axis=0), axis=1)) / 0.01 <= comb_limit * (1 + 1e-9)


def test_a_straight_line_gets_the_trapezoid_of_its_speed_and_acceleration_limits():
    """One joint along u at unit rate: u' may reach v, u'' may be a, so rest to rest over L takes
    L / v + v / a (the trapezoid), and the profile's peak is v."""
    n, length = 2001, 2.0
    q1 = np.zeros((n, 6))
    q1[:, 0] = 1.0
    q2 = np.zeros((n, 6))
    du = length / (n - 1)
    v, a = 0.5, 0.4
    speed = phase_plane.phase_plane_speed(du, q1, q2, np.full(n, v), np.full(6, a))
    assert speed[0] == speed[-1] == 0.0 and abs(speed.max() - v) < 1e-9
    total = phase_plane.grid_times(du, speed)[-1]
    assert abs(total - (length / v + v / a)) < 0.02


def test_a_bend_lowers_the_ceiling_to_what_the_acceleration_allows():
    """Following a bend |q''| at speed u' takes |q''| u'^2 of the acceleration: the ceiling is
    sqrt(share * a / |q''|) where that is below the joints' speed limit."""
    q1, q2 = np.zeros((3, 6)), np.zeros((3, 6))
    q1[:, 0], q2[:, 0] = 0.1, [0.0, 2.0, 8.0]
    ceiling = phase_plane.speed_ceiling(q1, q2, np.full(3, np.inf), LIMITS, share=0.5)
    np.testing.assert_allclose(ceiling, [LIMITS.velocity[0] / 0.1, np.sqrt(0.3 / 2.0), np.sqrt(0.3 / 8.0)])


def test_the_ceiling_is_lowered_to_its_minimum_within_the_window():
    times = np.arange(10) * 0.1
    ceiling = np.array([5.0, 5.0, 5.0, 1.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0])
    np.testing.assert_allclose(phase_plane.lowered(ceiling, times, 0.2), [5, 1, 1, 1, 1, 1, 5, 5, 5, 5])


def test_the_smoothed_time_law_covers_the_same_length_from_rest_to_rest():
    u = np.linspace(0.0, 1.0, 201)
    speed = np.minimum(np.sqrt(2 * 0.5 * u), np.sqrt(2 * 0.5 * (1 - u)))  # bang-bang at u'' = +-0.5
    u_t, u_dot, u_ddot = phase_plane.smooth_time_law(u, np.minimum(speed, 0.3), 0.01, 0.4)
    assert u_t[0] == 0.0 and abs(u_t[-1] - 1.0) < 1e-9 and np.all(np.diff(u_t) >= 0)
    assert u_dot[0] == 0.0 and u_dot[-1] == 0.0 and u_dot.max() <= 0.3 + 1e-9
    # Averaging over the window leaves the jerk bounded: about 2 max|u''| / window.
    assert np.max(np.abs(np.diff(u_ddot))) / 0.01 < 2 * 0.5 / 0.4 * 1.5


def test_a_bending_joint_path_is_timed_faster_and_within_every_limit(monkeypatch):
    """The wrist turning along a stroke: one path-speed bound for the whole piece (Ruckig's profile
    alone) against a bound per point, each sample's speed, acceleration and jerk within limits."""
    import common.jaco.timing as timing

    settings = TimingSettings(comb_speed_m_s=0.1)  # 7.7 s against 8.6 s on 25 Dec (at 0.05 m/s the comb's limit binds: 9.6 s against 9.9 s)
    per_point = time_piece(BEND, TOOL, LIMITS, settings)
    monkeypatch.setattr(timing, "PHASE_PLANE_TRIES", ())
    whole = time_piece(BEND, TOOL, LIMITS, settings)
    assert len(per_point[0]) < 0.95 * len(whole[0])
    q = per_point[0]
    np.testing.assert_allclose(q[[0, -1]], BEND[[0, -1]], atol=1e-6)
    assert np.all(per_point[1][[0, -1]] == 0.0)
    _assert_within_limits(q, per_point[3][:, :3, 3], 0.1)


def _wave_try(rounds: int, share: float = 0.95, window_s: float = 0.4):
    settings = TimingSettings(comb_speed_m_s=0.05)
    spline = path_spline(WAVE, TOOL, LIMITS, settings)
    grid = np.linspace(0.0, spline.length, spline.segments * phase_plane.GRID_PER_SEGMENT + 1)
    comb = jm.forward_kinematics(spline(grid), TOOL)[:, :3, 3]
    ratio = settings.speed_limit(comb) / np.linalg.norm(np.gradient(comb, grid[1], axis=0), axis=1)

    def check(law):
        q = spline(law[0])
        at = jm.forward_kinematics(q, TOOL)[:, :3, 3]
        return phase_plane.overuse(q, at, settings.speed_limit(at), 0.01, LIMITS)

    law = phase_plane.refined_law(spline, ratio, LIMITS, 0.01, share, window_s, 0.98, check, rounds)
    return spline, law


def test_a_try_past_the_jerk_limit_is_slowed_where_it_breaks_it_until_it_keeps_every_limit():
    """The wrist waving along a path: the fast try's smoothed law breaks a limit somewhere (so alone
    it would be thrown away), lowered where it does it keeps every limit and still beats the
    safest try (a whole-piece fallback)."""
    assert _wave_try(rounds=1)[1] is None
    spline, law = _wave_try(rounds=12)
    assert law is not None
    q = spline(law[0])
    np.testing.assert_allclose(q[[0, -1]], WAVE[[0, -1]], atol=1e-6)
    _assert_within_limits(q, jm.forward_kinematics(q, TOOL)[:, :3, 3], 0.05)
    _, safe = _wave_try(rounds=1, share=0.5, window_s=1.0)
    assert len(law[0]) < 0.9 * len(safe[0])


def test_overuse_puts_a_jump_on_the_samples_its_differences_touch():
    q = np.repeat(jm.HOME_Q[None], 50, axis=0)
    q[25:, 0] += 1e-4  # a 0.1 mrad step: 100 rad/s^3 by third differences at 100 Hz
    comb = jm.forward_kinematics(q, TOOL)[:, :3, 3]
    use = phase_plane.overuse(q, comb, np.full(50, 0.05), 0.01, LIMITS)
    over = np.flatnonzero(use[:, 2] > 1.0)
    assert over.min() >= 22 and over.max() <= 27 and 24 in over and 25 in over
    assert np.all(phase_plane.slowdown(use)[over] < 1.0) and np.all(phase_plane.slowdown(use)[:20] == 1.0)
    still = np.repeat(jm.HOME_Q[None], 50, axis=0)
    assert not phase_plane.overuse(still, np.repeat(comb[:1], 50, axis=0), np.full(50, 0.05), 0.01, LIMITS).any()
