"""Near time-optimal timing along a joint path: the phase plane, then a smoothing for jerk.

`timing.time_piece` holds a whole piece to one bound on the path speed u' (Ruckig, 1 DOF), so
where the joint path bends hard in one spot the comb crawls all along it: strokes took 2.1-2.7x
the time-optimal bound (`studies.stroke_time`). This module times the same spline q(u) with a
bound per point instead:

1. The speed ceiling u'_max(u) on a grid: joint speed (|q'| u' <= v), comb speed (|dp/du| u' <=
   the speed zone's limit there), and the bend (|q''| u'^2 <= share * a, so that some of each
   joint's acceleration is left to changing speed).
2. Forward and backward passes at the largest path acceleration u'' the joints allow at each
   point (|q'' u'^2 + q' u''| <= share * a), from rest to rest: the classic phase-plane
   integration (as TOPP-RA and the Bobrow / Shin-McKay methods do), jerk left free.
3. The time law u(t) of that profile, sampled every dt; its speed u'(t) is then averaged over a
   moving window twice (zero outside the piece, so it still starts and ends at rest and covers the
   same length). A window of w seconds bounds u''' by about 2 max|u''| / w: the jerk the phase
   plane leaves free. Averaging would lift the speed where the ceiling dips between faster
   stretches, so the ceiling is first lowered to its minimum over the positions the profile
   passes within a window's time.
4. Averaging bounds the jerk the profile's own changes of speed make, not the jerk of the path's
   bends at speed (q''' u'^3, 3 q'' u' u''), so a smoothed law can still break a joint's jerk
   (or acceleration) limit in a few spots, and one spot was enough to throw the whole law away:
   on the click study's approach-stroke-retreat pieces the fastest try broke the jerk limit by up to
   1.5x and the piece fell back to a law 20-45 % slower. `refined_law` instead lowers the ceiling
   around each sample past a limit, by what that derivative's order asks (a speed k times lower
   takes the n-th derivative about k^n lower), and times it again, until every sample passes.

Nothing here is trusted: every law's samples are checked against the joint and comb limits
(`overuse`, the validator's finite differences) before `timing.time_piece` keeps it (else Ruckig's
profile), and the planner validates the whole trajectory again (`limits.validate`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from common.jaco import model as jm
from common.jaco.bspline import CubicBSpline

Law = tuple[np.ndarray, np.ndarray, np.ndarray]  # (u, u', u'') every dt
GRID_PER_SEGMENT = 2  # phase-plane grid points per spline segment (4: the same durations within 1 %)


def speed_ceiling(q1: np.ndarray, q2: np.ndarray, comb_ratio: np.ndarray, limits: jm.JointLimits, share: float) -> np.ndarray:
    """(N,) the largest path speed u' at each grid point (q1, q2: (N, 6) q', q''; comb_ratio:
    (N,) the comb's speed limit over |dp/du| there)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        joint = np.min(np.where(np.abs(q1) > 1e-12, limits.velocity / np.abs(q1), np.inf), axis=1)
        bend = np.min(np.where(np.abs(q2) > 1e-12, np.sqrt(share * limits.acceleration / np.abs(q2)), np.inf), axis=1)
    return np.minimum.reduce([joint, bend, comb_ratio])


def phase_plane_speed(du: float, q1: np.ndarray, q2: np.ndarray, ceiling: np.ndarray, acceleration: np.ndarray) -> np.ndarray:
    """(N,) the time-optimal path speed u' from rest to rest on a grid of spacing du, under the
    ceiling and the joints' `acceleration` (6,): |q'' u'^2 + q' u''| <= acceleration."""
    # With x = u'^2, joint j allows u'' in [-alpha_j - beta_j x, alpha_j - beta_j x]:
    # alpha = a / |q'|, beta = q'' / q'; joints at rest (q' ~ 0) bound nothing here.
    moving = np.abs(q1) > 1e-12
    with np.errstate(divide="ignore", invalid="ignore"):
        alpha = np.where(moving, acceleration / np.abs(q1), np.inf).tolist()
        beta = np.where(moving, q2 / np.where(moving, q1, 1.0), 0.0).tolist()
    top = (np.minimum(ceiling, 1e6) ** 2).tolist()  # in x the passes are linear in du
    n, step = len(top), 2.0 * du
    forward, backward = [0.0] * n, [0.0] * n
    for k in range(n - 1):  # a loop over scalars: the passes are sequential, and small numpy calls cost more
        x = forward[k]
        rise = min(a - b * x for a, b in zip(alpha[k], beta[k]))
        forward[k + 1] = min(top[k + 1], x + step * rise) if rise > 0 else min(top[k + 1], x)
    for k in range(n - 1, 0, -1):
        x = backward[k]
        fall = max(-a - b * x for a, b in zip(alpha[k], beta[k]))
        backward[k - 1] = min(top[k - 1], x - step * fall) if fall < 0 else min(top[k - 1], x)
    return np.sqrt(np.maximum(np.minimum(forward, backward), 0.0))


def grid_times(du: float, speed: np.ndarray) -> np.ndarray:
    """(N,) the time at each grid point of a profile: each step at the mean of its ends' speeds."""
    return np.concatenate([[0.0], np.cumsum(du / np.maximum(0.5 * (speed[1:] + speed[:-1]), 1e-9))])


def lowered(ceiling: np.ndarray, times: np.ndarray, window_s: float) -> np.ndarray:
    """The ceiling at each grid point lowered to its minimum over the points the profile passes
    within `window_s` of it (so that averaging the speed over that window cannot exceed it)."""
    lo = np.searchsorted(times, times - window_s, side="left")
    hi = np.searchsorted(times, times + window_s, side="right")  # the window is [lo, hi), never empty
    # Minima over windows of any length from a table of minima over lengths 1, 2, 4, ...
    table = [ceiling]
    while 2 ** len(table) <= len(ceiling):
        half = 2 ** (len(table) - 1)
        table.append(np.minimum(table[-1][:-half], table[-1][half:]))
    level = np.floor(np.log2(hi - lo)).astype(int)
    out = np.empty_like(ceiling)
    for j in np.unique(level):
        at = level == j
        out[at] = np.minimum(table[j][lo[at]], table[j][hi[at] - 2**j])
    return out


def smooth_time_law(u: np.ndarray, speed: np.ndarray, dt: float, window_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The profile's time law sampled every dt, its speed averaged twice over `window_s` / 2:
    (u, u', u'') at t = 0, dt, ..., from rest to rest over the same length."""
    times = grid_times(u[1] - u[0], speed)
    t = np.arange(int(np.ceil(times[-1] / dt)) + 1) * dt
    u_dot = np.interp(np.interp(t, times, u), u, speed)
    box = np.ones(max(1, int(round(window_s / 2 / dt))))
    for _ in range(2):
        u_dot = np.convolve(u_dot, box / len(box))  # starts and ends at rest, as the profile does
    u_dot *= u[-1] / (np.sum(u_dot[1:] + u_dot[:-1]) * dt / 2)  # the same length, by the trapezoid rule
    u_t = np.concatenate([[0.0], np.cumsum((u_dot[1:] + u_dot[:-1]) * dt / 2)])
    return np.minimum(u_t, u[-1]), u_dot, np.gradient(u_dot, dt)


def overuse(q: np.ndarray, comb: np.ndarray, comb_limit: np.ndarray, dt: float, limits: jm.JointLimits) -> np.ndarray:
    """(M, 4) for each sample of q (M, 6) every dt, from rest to rest: the largest share of its
    limit that a joint's speed, acceleration and jerk (finite differences touching the sample, as
    `limits.validate` takes them) and the comb's speed (comb (M, 3), its limit (M,)) use there."""
    m = len(q)
    padded = np.vstack([np.repeat(q[:1], 3, axis=0), q, np.repeat(q[-1:], 3, axis=0)])
    out = np.zeros((m, 4))
    for order, limit in ((1, limits.velocity), (2, limits.acceleration), (3, limits.jerk)):
        share = np.max(np.abs(np.diff(padded, n=order, axis=0)) / dt**order / limit, axis=1)
        # difference i spans padded samples i..i+order, i.e. samples i-3..i+order-3
        for lag in range(order + 1):
            out[:, order - 1] = np.maximum(out[:, order - 1], share[3 - lag:3 - lag + m])
    step = np.linalg.norm(np.diff(comb, axis=0), axis=1) / dt / np.minimum(comb_limit[:-1], comb_limit[1:])
    out[:-1, 3] = step
    out[1:, 3] = np.maximum(out[1:, 3], step)
    return out


def slowdown(use: np.ndarray) -> np.ndarray:
    """(M,) how much slower each sample's path speed must be for the shares `use` (M, 4) of
    `overuse` to come within their limits: a share k of a speed limit asks 1/k, of an
    acceleration limit 1/sqrt(k), of a jerk limit 1/k^(1/3); 1 where every limit holds."""
    with np.errstate(divide="ignore"):
        scale = np.where(use > 1.0, use ** -(1.0 / np.array([1.0, 2.0, 3.0, 1.0])), 1.0)
    return scale.min(axis=1)


REFINE_STEP = 0.97  # each round lowers the ceiling a little more than the overuse asks, to converge


def refined_law(spline: CubicBSpline, comb_ratio: np.ndarray, limits: jm.JointLimits, dt: float, share: float,
                window_s: float, margin: float, check: Callable[[Law], np.ndarray], rounds: int) -> Law | None:
    """(u, u', u'') every dt along `spline`, from rest to rest, for one (acceleration share,
    window): the phase plane's profile under the ceiling, then smoothed (steps 1-3), its ceiling lowered where `check(law)` ((M, 4) `overuse` of the
    law's samples) finds a sample past a limit, until none is; None after `rounds` tries.

    Each sample past a limit lowers the ceiling over the stretch of u the law passes within half a
    window's time of it (the two box averages of window / 2 spread a spot's speed over that much),
    by `slowdown`."""
    u = np.linspace(0.0, spline.length, spline.segments * GRID_PER_SEGMENT + 1)
    du, q1, q2 = u[1] - u[0], spline(u, 1), spline(u, 2)
    ceiling = margin * speed_ceiling(q1, q2, comb_ratio, limits, share)
    acceleration = share * limits.acceleration
    for _ in range(rounds):
        speed = phase_plane_speed(du, q1, q2, ceiling, acceleration)
        law = smooth_time_law(u, phase_plane_speed(du, q1, q2, lowered(ceiling, grid_times(du, speed), window_s),
                                                   acceleration), dt, window_s)
        scale = slowdown(check(law))
        if scale.min() >= 1.0:
            return law
        scale = lowered(scale, np.arange(len(scale)) * dt, window_s * 0.5)
        at = np.clip(np.searchsorted(law[0], u), 0, len(scale) - 1)
        ceiling = ceiling * np.where(scale[at] < 1.0, REFINE_STEP * scale[at], 1.0)
    return None
