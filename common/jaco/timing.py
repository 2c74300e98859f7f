"""Time-parameterisation of joint waypoints with Ruckig: jerk-limited, sampled at the control rate.

A trajectory is a list of pieces, each a run of joint waypoints that starts and ends at rest
(the transit to the approach; approach line + stroke + retreat line). Each piece is timed as one
path, not as a chain of joint-space segments:

1. The waypoints (densified to <= 0.02 rad steps) get a path length s in "comb metres at full
   speed": each step counts for the time it takes at the comb speed limit or at the joints'
   velocity limits, whichever is longer, times the comb speed limit. Where only the comb limits,
   s is the comb's arc length; where a joint limits (the wrist turning fast on a bending stroke,
   a transit swinging the base), s stretches, so that |q'| stays within v_joint / v_comb and no
   single spot forces the whole piece to crawl. (With s = comb length plus 0.01 m per rad of
   joint motion, a 0.8 m transit took 65 s at a 0.05 m/s comb limit; now 37 s; the stroke of
   the same plan 22 s, now 19 s: `click_study` paths, KINEMATICS.md.)
2. A uniform cubic B-spline q(u) through control points resampled every `spline_step_m` of s
   (`bspline.py`) makes the joint path C2, with exact bounds on |q'|, |q''|, |q'''| per joint.
   Step 3 takes one bound on u' for the whole piece, so the segment that allows least would set
   the pace everywhere (a transit whose joints bend hard in one spot crawled all along: 36.5 s
   for a 16 s path). So each segment's speed bound is computed from its own derivatives, the
   segments that allow more get a shorter share of u (by min bound / own bound, spread and
   smoothed over `REPARAM_WINDOW` segments so the compression itself adds little curvature),
   and the spline is refit; twice (`REPARAM_PASSES`). The same transit now takes 20.0 s.
3. The chain rule turns joint limits into bounds on the path parameter u: joint velocity is
   q' u', acceleration q'' u'^2 + q' u'', jerk q''' u'^3 + 3 q'' u' u'' + q' u''' (primes on u
   are time derivatives here). We take the largest bounds on u', u'', u''' that keep every joint
   within its limits and the comb (|dp/du| u') within the comb speed limit. How much of the
   acceleration and jerk budgets the cruising speed may take, leaving the rest to speeding up and
   slowing down, is chosen per piece from `BUDGET_SPLITS`, whichever gives the shortest profile
   (the even split held a bending stroke to 10.3 s that another times in 9.9 s).
4. Ruckig times u from rest to rest under those bounds (1 DOF, offline `calculate`); sampling it
   every 1/control_rate s gives q, dq, ddq.
5. The same spline is also timed with a bound per point (`phase_plane.py`: the phase plane's
   forward and backward passes, then smoothed for jerk), and where that law's samples break a
   limit the bound is lowered there and the law timed again (`phase_plane.refined_law`); the
   first of `PHASE_PLANE_TRIES` that passes replaces Ruckig's profile where it is faster. On the
   click study's plans (`studies.stroke_time --clicks 8`, 25 Dec) the per-point bound took strokes
   from 9.0 to 6.9 s (median) and whole plans from 24.9 to 20.6 s, for ~20 ms more planning per
   plan; lowering it only where it breaks a limit, instead of throwing a try away and falling back
   to a slower one (`studies.stroke_time --clicks 20 --start chain`, 25 Dec, session 25): strokes
   4.9 -> 3.9 s, 1.3x -> 1.1x their jerk-free time-optimal bound, whole plans 13.9 -> 12.0 s.

Why not chain 6-DOF Ruckig segments through via points with chosen via velocities (tried first):
each jerk-limited segment must meet its via state exactly and cannot change velocity much in the
30-200 ms a segment lasts, so the comb went stop-and-go (0.001 to 0.047 m/s within one stroke
under a 0.05 m/s limit). Timing one smooth path keeps the comb at a steady speed along it.
Ruckig's waypoint feature (`intermediate_positions`) is never used: the free version sends the
problem to a cloud API.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import ruckig

from common.jaco import model as jm
from common.jaco import phase_plane
from common.jaco.bspline import CubicBSpline
from common.jaco.speed_zone import SpeedZone, comb_speed_limit

COMB_SPEED_HARD_CAP_M_S = 0.15  # linear speed cap of the assistive feeding arm in the field notes
REPARAM_WINDOW = 11  # spline segments over which the path parameter's compression is smoothed
# Shares of the acceleration and jerk budgets the cruising speed may take (SplineBounds.path): each
# piece is timed with every split and keeps the fastest; the re-parameterisation compares by the first.
BUDGET_SPLITS = ((0.5, 1 / 3), (0.7, 0.4), (0.85, 0.45), (0.3, 0.25))
REPARAM_PASSES = 2  # each evens out what the one before left (a long transit's cruise time: 35 -> 24 -> 19 s)
PHASE_PLANE_TRIES = ((0.95, 0.4), (0.7, 0.6))  # (acceleration share, smoothing window s)
PHASE_PLANE_ROUNDS = 12  # of lowering the ceiling where a try's samples break a limit


@dataclass(frozen=True, kw_only=True)
class TimingSettings:
    """comb_speed_m_s: the comb's speed limit (a user setting); with a `speed_zone`, only near the
    head, and the zone's faster limit away from it (transits)."""

    comb_speed_m_s: float = 0.05
    speed_zone: SpeedZone | None = None
    control_rate_hz: float = 100.0
    # Control-point spacing along the path. The B-spline averages the IK waypoints' jitter over
    # this much: at 5 mm it followed it, and the jerk it took held strokes to 7.5 s (median of
    # `studies.stroke_time --start ready`, 25 Dec); at 10 mm 5.9 s, the comb within the same
    # ~2 mm of the waypoints sideways (at 20 mm up to 5 mm).
    spline_step_m: float = 0.01
    bound_margin: float = 0.98  # use this fraction of each derived path-parameter bound

    def __post_init__(self) -> None:
        if not 0 < self.comb_speed_m_s <= COMB_SPEED_HARD_CAP_M_S:
            raise ValueError(f"comb speed must be in (0, {COMB_SPEED_HARD_CAP_M_S}] m/s, got {self.comb_speed_m_s}")
        if self.speed_zone is not None and not 0 < self.speed_zone.far_m_s <= COMB_SPEED_HARD_CAP_M_S:
            raise ValueError(f"transit speed must be in (0, {COMB_SPEED_HARD_CAP_M_S}] m/s, got {self.speed_zone.far_m_s}")
        if self.control_rate_hz <= 0 or self.spline_step_m <= 0 or not 0 < self.bound_margin <= 1:
            raise ValueError("TimingSettings: control_rate_hz and spline_step_m must be > 0, bound_margin in (0, 1]")

    def speed_limit(self, points: np.ndarray) -> np.ndarray:
        """(N,) the comb's speed limit (m/s) at comb positions (N, 3)."""
        return comb_speed_limit(self.speed_zone, self.comb_speed_m_s, points)


@dataclass(frozen=True)
class TimedTrajectory:
    """Samples every 1/control_rate s from t = 0 (rest) to `duration` (rest); SDK joint convention."""

    times: np.ndarray  # (M,) s
    q: np.ndarray  # (M, 6) rad
    dq: np.ndarray  # (M, 6) rad/s
    ddq: np.ndarray  # (M, 6) rad/s^2
    comb_poses: np.ndarray  # (M, 4, 4) tool poses in the base frame
    duration: float  # s
    peak_joint_speed: np.ndarray  # (6,) rad/s, max |dq| over the samples
    peak_comb_speed: float  # m/s, finite differences of the sampled comb positions


def densify(q: np.ndarray, max_step_rad: float = 0.02) -> np.ndarray:
    """Waypoints (K, 6) with joint-space points inserted so that no joint steps over max_step_rad."""
    steps = np.diff(q, axis=0)
    counts = np.maximum(1, np.ceil(np.max(np.abs(steps), axis=1) / max_step_rad).astype(int))
    # Point j of the n between waypoints k and k+1 is q[k] + (q[k+1] - q[k]) * j / n, all at once.
    k, n = np.repeat(np.arange(len(counts)), counts), np.repeat(counts, counts)
    j = np.arange(len(k)) - np.repeat(np.cumsum(counts) - counts, counts)
    return np.vstack([q[k] + steps[k] * (j / n)[:, None], q[-1:]])


def _min_ratio(numerator: np.ndarray, denominator: np.ndarray) -> float:
    """min over joints of numerator / denominator, ignoring joints whose denominator is ~0."""
    out = np.full(len(numerator), np.inf)
    return float(np.min(np.divide(numerator, denominator, out=out, where=denominator > 1e-12)))


GRID_PER_SEGMENT = 16  # comb positions per spline segment where the comb's speed is checked


@dataclass(frozen=True)
class SplineBounds:
    """What bounds the path speed along one spline, computed once: per segment, its joints' max
    |q'|, |q''|, |q'''| (each (segments, 6)); per step of a grid of `GRID_PER_SEGMENT` points a
    segment, the largest u' at which the comb keeps its speed limit there."""

    d1: np.ndarray
    d2: np.ndarray
    d3: np.ndarray
    comb_ratio: np.ndarray

    @classmethod
    def of(cls, spline: CubicBSpline, tool: jm.Tool | None, settings: TimingSettings) -> SplineBounds:
        d1, d2, d3 = spline.segment_derivative_bounds(GRID_PER_SEGMENT)
        grid = np.linspace(0.0, spline.length, spline.segments * GRID_PER_SEGMENT + 1)
        comb = jm.forward_kinematics(spline(grid), tool)[:, :3, 3]
        rate = np.linalg.norm(np.diff(comb, axis=0), axis=1) / (grid[1] - grid[0])
        allowed = settings.speed_limit(comb)
        return cls(d1, d2, d3, np.minimum(allowed[:-1], allowed[1:]) / np.maximum(rate, 1e-12))

    def path(self, limits: jm.JointLimits, margin: float, split: tuple[float, float] = (0.5, 1 / 3)) -> tuple[float, float, float]:
        """Largest (u', u'', u''') bounds that keep every joint and the comb within their limits
        along the whole spline, times `margin`. `split`: the shares of the budgets the cruising
        speed may take: of the acceleration for q'' u'^2, and of the jerk for q''' u'^3 and again
        for 3 q'' u' u''; the rest is left to speeding up and slowing down (BUDGET_SPLITS)."""
        d1, d2, d3 = self.d1.max(axis=0), self.d2.max(axis=0), self.d3.max(axis=0)
        v, a, j = limits.velocity, limits.acceleration, limits.jerk
        accel_share, jerk_share = split
        speed = min(
            float(np.min(self.comb_ratio)),
            _min_ratio(v, d1),
            _min_ratio(accel_share * a, d2) ** 0.5,
            _min_ratio(jerk_share * j, d3) ** (1 / 3),
        ) * margin
        accel = min(_min_ratio(a - d2 * speed**2, d1), _min_ratio(jerk_share * j, 3 * d2 * speed)) * margin
        jerk = _min_ratio(j - d3 * speed**3 - 3 * d2 * speed * accel, d1) * margin
        return speed, accel, jerk

    def per_segment(self, limits: jm.JointLimits) -> np.ndarray:
        """(segments,) the path speed u' each segment alone would allow: the speed terms of
        `path` (comb, joint velocity, and the acceleration and jerk that cruising there takes)
        from that segment's own derivatives."""
        v, a, j = limits.velocity, limits.acceleration, limits.jerk
        with np.errstate(divide="ignore"):
            terms = (self.comb_ratio.reshape(len(self.d1), GRID_PER_SEGMENT).min(axis=1), np.min(v / self.d1, axis=1),
                     np.min(0.5 * a / self.d2, axis=1) ** 0.5, np.min(j / 3 / self.d3, axis=1) ** (1 / 3))
        return np.minimum.reduce(terms)


def _compression(bounds: np.ndarray, window: int = REPARAM_WINDOW) -> np.ndarray:
    """(segments,) factors <= 1 by which to shorten each segment's share of the path parameter so
    that every segment allows about the slowest one's speed: min(bounds) / bounds, spread by a
    running maximum and then averaged over `window` segments (both only raise a factor, so no
    segment is sped past its own bound, and the factors change gently)."""
    factor = np.min(bounds) / bounds
    pad = window // 2
    padded = np.pad(factor, pad, mode="edge")
    spread = np.max(np.lib.stride_tricks.sliding_window_view(padded, window), axis=1)
    return np.convolve(np.pad(spread, pad, mode="edge"), np.full(window, 1.0 / window), mode="valid")


def sample_profile(profile: ruckig.Trajectory, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity and acceleration of a 1-DOF Ruckig profile at `times` (within its duration).

    A rest-to-rest profile is seven phases of constant jerk; evaluating their polynomials in numpy
    (Ruckig's own formula) replaces one `at_time` call per sample: 0.07 ms instead of 7 ms for a
    20 s piece (2033 samples, measured on the project's 2-core machine under load). A profile that
    starts with a brake phase (never, from rest) falls back to `at_time`.
    """
    phases = profile.profiles[0][0]
    if phases.brake.duration > 0:
        return tuple(np.array([profile.at_time(t)[i][0] for t in times]) for i in range(3))
    starts = np.concatenate([[0.0], np.cumsum(phases.t)])
    k = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, len(phases.t) - 1)
    tau = times - starts[k]
    p, v, a, j = (np.asarray(x, dtype=np.float64)[k] for x in (phases.p[:-1], phases.v[:-1], phases.a[:-1], phases.j))
    return p + tau * (v + tau * (a / 2 + tau * j / 6)), v + tau * (a + tau * j / 2), a + tau * j


def path_parameter(q: np.ndarray, tool: jm.Tool | None, limits: jm.JointLimits,
                   settings: TimingSettings) -> tuple[np.ndarray, np.ndarray]:
    """Waypoints q (K, 6) densified, and their path parameter s (step 1): (dense, s)."""
    dense = densify(q) if len(q) > 1 else q
    comb = jm.forward_kinematics(dense, tool)[:, :3, 3]
    # Path length in "comb metres at full speed": each step counts for the time it needs at the
    # comb's speed limit there or at the joints' velocity limits, whichever is longer, times the
    # comb speed (so where a speed zone allows the comb more, a metre counts for less).
    joint_time = np.max(np.abs(np.diff(dense, axis=0)) / limits.velocity, axis=1)
    allowed = settings.speed_limit(comb)
    comb_time = np.linalg.norm(np.diff(comb, axis=0), axis=1) / np.minimum(allowed[:-1], allowed[1:])
    steps = settings.comb_speed_m_s * np.maximum(comb_time, joint_time)
    return dense, np.concatenate([[0.0], np.cumsum(steps)])


def path_spline(q: np.ndarray, tool: jm.Tool | None, limits: jm.JointLimits, settings: TimingSettings) -> CubicBSpline | None:
    """The C2 joint path through waypoints q (K, 6) before re-parameterisation (steps 1-2); None
    when nothing moves."""
    dense, s = path_parameter(q, tool, limits, settings)
    return _fit(s, dense, settings.spline_step_m) if s[-1] >= 1e-9 else None


def time_piece(q: np.ndarray, tool: jm.Tool | None, limits: jm.JointLimits, settings: TimingSettings) -> tuple[np.ndarray, ...]:
    """Rest-to-rest samples (q, dq, ddq, comb poses) along waypoints q (K, 6), K >= 1."""
    dt = 1.0 / settings.control_rate_hz
    dense, s = path_parameter(q, tool, limits, settings)
    if s[-1] < 1e-9:  # nothing moves: a single sample at rest
        rest = np.zeros((1, jm.N_JOINTS))
        return dense[:1], rest, rest.copy(), jm.forward_kinematics(dense[:1], tool)
    spline = _fit(s, dense, settings.spline_step_m)
    bounds = SplineBounds.of(spline, tool, settings)
    best = bounds.path(limits, settings.bound_margin)
    # One bound on u' holds for the whole piece, so the segment that allows least would set the
    # pace everywhere: shorten the others' share of u until each allows about as much, and refit.
    # A refit is kept only if it cruises through the piece faster (on an evenly bound stroke it can
    # come out a little slower: the refit's control points differ).
    for _ in range(REPARAM_PASSES):
        local = bounds.per_segment(limits)
        if not (np.all(np.isfinite(local)) and local.min() > 0):
            break
        edges = np.concatenate([[0.0], np.cumsum(_compression(local) * spline.step)])
        s = np.interp(s, np.arange(spline.segments + 1) * spline.step, edges)
        refit = _fit(s, dense, settings.spline_step_m * edges[-1] / spline.length)
        refit_bounds = SplineBounds.of(refit, tool, settings)
        refit_best = refit_bounds.path(limits, settings.bound_margin)
        if refit.length / refit_best[0] >= spline.length / best[0]:
            break
        spline, bounds, best = refit, refit_bounds, refit_best
    # How the budgets are split between cruising and changing speed: whichever split gives the
    # shortest profile (each keeps every joint within its limits).
    profile = min((_profile(spline.length, bounds.path(limits, settings.bound_margin, split)) for split in BUDGET_SPLITS),
                  key=lambda p: p.duration)
    # Sample up to the next multiple of dt; past its end the profile holds at rest.
    times = np.arange(int(np.ceil(profile.duration / dt - 1e-9)) + 1) * dt
    best = _sampled(spline, tool, *sample_profile(profile, np.minimum(times, profile.duration)))
    # A bound per point rather than one for the whole piece (phase_plane.py), lowered where its
    # samples break a limit until none does: kept where it is faster.
    grid = np.linspace(0.0, spline.length, spline.segments * phase_plane.GRID_PER_SEGMENT + 1)
    comb = jm.forward_kinematics(spline(grid), tool)[:, :3, 3]
    comb_ratio = settings.speed_limit(comb) / np.maximum(np.linalg.norm(np.gradient(comb, grid[1], axis=0), axis=1), 1e-12)

    def check(law: tuple[np.ndarray, ...]) -> np.ndarray:
        q_t = spline(law[0])
        comb_at = jm.forward_kinematics(q_t, tool)[:, :3, 3]
        return phase_plane.overuse(q_t, comb_at, settings.speed_limit(comb_at), dt, limits)

    for share, window_s in PHASE_PLANE_TRIES:  # the first that passes: they go from fastest to safest
        law = phase_plane.refined_law(spline, comb_ratio, limits, dt, share, window_s, settings.bound_margin, check,
                                      PHASE_PLANE_ROUNDS)
        if law is not None:
            return _sampled(spline, tool, *law) if len(law[0]) < len(best[0]) else best
    return best


def _sampled(spline: CubicBSpline, tool: jm.Tool | None, u: np.ndarray, u_dot: np.ndarray,
             u_ddot: np.ndarray) -> tuple[np.ndarray, ...]:
    """(q, dq, ddq, comb poses) at path parameters u moving at u', u''."""
    q_t, q1, q2 = spline(u), spline(u, 1), spline(u, 2)
    dq = q1 * u_dot[:, None]
    ddq = q2 * (u_dot**2)[:, None] + q1 * u_ddot[:, None]
    return q_t, dq, ddq, jm.forward_kinematics(q_t, tool)


def _profile(length: float, bounds: tuple[float, float, float]) -> ruckig.Trajectory:
    """The 1-DOF rest-to-rest profile over `length` under (u', u'', u''') bounds."""
    speed, accel, jerk = bounds
    params = ruckig.InputParameter(1)
    params.current_position, params.target_position = [0.0], [length]
    params.max_velocity, params.max_acceleration, params.max_jerk = [speed], [accel], [jerk]
    profile = ruckig.Trajectory(1)
    result = ruckig.Ruckig(1).calculate(params, profile)
    if result not in (ruckig.Result.Working, ruckig.Result.Finished):
        raise RuntimeError(f"Ruckig could not time the path: {result}")
    return profile


def _fit(s: np.ndarray, dense: np.ndarray, step: float) -> CubicBSpline:
    """The B-spline through `dense` waypoints (K, 6) at path parameters s (K,), control points
    resampled about `step` apart."""
    count = max(2, int(np.ceil(s[-1] / step)) + 1)
    s_control = np.linspace(0.0, s[-1], count)
    control = np.column_stack([np.interp(s_control, s, dense[:, i]) for i in range(jm.N_JOINTS)])
    return CubicBSpline(control, s_control[1])


def time_trajectory(
    pieces: list[np.ndarray],
    tool: jm.Tool | None = None,
    limits: jm.JointLimits | None = None,
    settings: TimingSettings | None = None,
) -> TimedTrajectory:
    """Chain rest-to-rest pieces (each (K_i, 6) joint waypoints) into one sampled trajectory.

    Each piece must start where the previous one ended.
    """
    limits = limits or jm.JointLimits()
    settings = settings or TimingSettings()
    parts = [time_piece(np.asarray(p, dtype=np.float64), tool, limits, settings) for p in pieces]
    return join_pieces(parts, settings.control_rate_hz)


def join_pieces(parts: list[tuple[np.ndarray, ...]], control_rate_hz: float) -> TimedTrajectory:
    """One trajectory from `time_piece` results, in order: what `time_trajectory` returns for their
    waypoints, so a planner may time a piece once and reuse it in several candidate trajectories."""
    # Pieces meet at rest, so each one's first sample repeats the previous one's last: drop it.
    q, dq, ddq, poses = (np.concatenate([part[i] if k == 0 else part[i][1:] for k, part in enumerate(parts)]) for i in range(4))
    dt = 1.0 / control_rate_hz
    times = np.arange(len(q)) * dt
    comb_speed = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1) / dt
    return TimedTrajectory(
        times, q, dq, ddq, poses, float(times[-1]), np.max(np.abs(dq), axis=0), float(np.max(comb_speed, initial=0.0))
    )
