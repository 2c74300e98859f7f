"""Combing dynamics: a comb stroke drags the strands its teeth catch, and the hair follows.

The comb's tool frame: z = teeth pointing into the hair, y = stroke direction, origin = comb
centre at the tips of the teeth; x spans the comb's width. Each step the comb sweeps a slab of its
width from the tips out to its back (`tooth_m`, plus BODY_M swept by the comb's back and the
hand). Strand vertices in it are carried to the tooth line, pressed into the teeth if the back met
them, and slide part way down the teeth towards the tips, as strands under tension do. The strand
between its root and the comb is then pulled taut towards the comb (one backward and one forward
pass of FABRIK, the inextensible-chain solver), the rest trails behind (follow-the-leader), and
all of it is kept out of the head. A comb moving along a strand thus straightens it along the
stroke; one moving across the flow drags the hair across; hair deeper than the tips is untouched.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .head import Head
from .strands import Strands, push_out

STEP_M = 0.003  # comb travel between dynamics steps
CLEARANCE_M = 0.001  # hair stays this far out of the scalp
COLLISION_PASSES = 2
SLIDE = 0.7  # fraction of its height above the tips a caught vertex keeps each step
BODY_M = 0.02  # the comb's back (and the hand) sweep this much hair beyond the teeth


@dataclass(frozen=True)
class StrokeResult:
    """What a stroke did: strands touched, vertex catches summed over steps, dynamics steps."""

    strands_moved: int
    catches: int
    steps: int


def resample_poses(poses: np.ndarray, step_m: float = STEP_M) -> np.ndarray:
    """Comb poses (N, 4, 4) resampled so consecutive origins are at most step_m apart."""
    out = [poses[0]]
    for a, b in zip(poses[:-1], poses[1:], strict=True):
        n = max(1, int(np.ceil(np.linalg.norm(b[:3, 3] - a[:3, 3]) / step_m)))
        for u in np.arange(1, n + 1) / n:
            T = np.eye(4)
            T[:3, 3] = (1 - u) * a[:3, 3] + u * b[:3, 3]
            y = (1 - u) * a[:3, 1] + u * b[:3, 1]
            z = (1 - u) * a[:3, 2] + u * b[:3, 2]
            x = np.cross(y, z)
            x /= np.linalg.norm(x)
            z = np.cross(x, y / np.linalg.norm(y))
            T[:3, 0], T[:3, 1], T[:3, 2] = x, np.cross(z, x), z
            out.append(T)
    return np.array(out)


def _place(anchor: np.ndarray, free: np.ndarray, length: np.ndarray) -> np.ndarray:
    """The point `length` from anchor towards free (rows)."""
    d = free - anchor
    return anchor + d * (length / np.maximum(np.linalg.norm(d, axis=1), 1e-12))[:, None]


def _pull_taut(pts: np.ndarray, rest: np.ndarray, held: np.ndarray) -> np.ndarray:
    """FABRIK pass towards the comb: vertices before each strand's `held` index (the outermost
    caught vertex, which stays where the comb put it) are re-placed from it back to the root,
    then every segment's rest length is restored from the (fixed) root outwards."""
    for j in range(pts.shape[1] - 2, 0, -1):
        rows = held > j
        pts[rows, j] = _place(pts[rows, j + 1], pts[rows, j], rest[rows, j])
    return _follow_the_leader(pts, rest)


def _follow_the_leader(pts: np.ndarray, rest: np.ndarray) -> np.ndarray:
    """Restore every segment's rest length from the fixed root outwards."""
    for j in range(1, pts.shape[1]):
        pts[:, j] = _place(pts[:, j - 1], pts[:, j], rest[:, j - 1])
    return pts


def comb(head: Head, strands: Strands, poses_head: np.ndarray, width_m: float, tooth_m: float) -> StrokeResult:
    """Apply one stroke of comb poses (N, 4, 4, head frame) to `strands` in place."""
    if width_m <= 0 or tooth_m <= 0:
        raise ValueError(f"comb width and tooth depth must be positive, got {width_m}, {tooth_m}")
    poses = resample_poses(poses_head)
    # Only strands that come near the stroke can be caught.
    reach = width_m / 2 + tooth_m + BODY_M + 0.01
    lo, hi = poses[:, :3, 3].min(0) - reach, poses[:, :3, 3].max(0) + reach
    near = np.nonzero(((strands.points >= lo) & (strands.points <= hi)).all(-1).any(-1))[0]
    pts, rest = strands.points[near].copy(), strands.rest_len[near]
    touched = np.zeros(len(near), bool)
    catches = 0
    for k in range(1, len(poses)):
        R, o = poses[k][:3, :3], poses[k][:3, 3]
        step = np.linalg.norm(o - poses[k - 1][:3, 3])
        q = (pts - o) @ R  # vertex coordinates in the comb frame
        caught = (np.abs(q[..., 0]) <= width_m / 2) & (q[..., 2] <= 0.0) & (q[..., 2] >= -tooth_m - BODY_M)
        caught &= (q[..., 1] <= 0.001) & (q[..., 1] >= -(step + 0.002))
        caught[:, 0] = False  # roots are fixed in the scalp
        rows = np.nonzero(caught.any(1))[0]
        if len(rows) == 0:
            continue
        catches += int(caught.sum())
        touched[rows] = True
        sub, c = pts[rows], caught[rows]
        held = c.shape[1] - 1 - np.argmax(c[:, ::-1], axis=1)
        # Caught vertices are carried to the tooth line; the strand beyond them is threaded
        # through the teeth, so none of it may stay behind the comb.
        beyond = np.arange(c.shape[1])[None, :] > held[:, None]
        qr = q[rows]
        at_comb = (np.abs(qr[..., 0]) <= width_m / 2 + 0.01) & (qr[..., 2] <= 0.0) & (qr[..., 1] < 0.0)
        at_comb &= qr[..., 2] >= -tooth_m - BODY_M
        push = c | (beyond & at_comb)
        sub[push] -= qr[push][:, 1:2] * R[:, 1]
        dz = np.maximum(qr[c][:, 2], -tooth_m) * SLIDE - qr[c][:, 2]
        sub[c] += dz[:, None] * R[:, 2]
        sub = _pull_taut(sub, rest[rows], held)
        for _ in range(COLLISION_PASSES):  # out of the head without stretching the hair
            tail = sub[:, 1:].reshape(-1, 3)  # roots stay where they grow
            sub[:, 1:] = push_out(head, tail, np.full(len(tail), CLEARANCE_M)).reshape(len(sub), -1, 3)
            sub = _follow_the_leader(sub, rest[rows])
        pts[rows] = sub
    strands.points[near] = pts
    return StrokeResult(strands_moved=int(touched.sum()), catches=catches, steps=len(poses) - 1)
