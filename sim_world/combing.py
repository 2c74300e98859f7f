"""Combing dynamics: a comb stroke drags the strands its teeth catch, and the hair follows.

The comb's tool frame: z = teeth pointing into the hair, y = stroke direction, origin = comb
centre at the tips of the teeth; x spans the comb's width. The comb is symmetric: poses whose y
axis points against their motion are turned so the face moving forward leads, and a step along
the teeth (into or out of the hair) catches nothing: the teeth slide between the strands. Each step the comb sweeps a slab of its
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
ALONG_TEETH = 0.7  # a step whose motion is more than this share along the teeth moves no hair


@dataclass(frozen=True)
class StrokeResult:
    """What a stroke did: strands touched, vertex catches summed over steps, dynamics steps."""

    strands_moved: int
    catches: int
    steps: int


def resample_poses(poses: np.ndarray, step_m: float = STEP_M) -> np.ndarray:
    """Comb poses (N, 4, 4) resampled at equal spacing of at most step_m along the path of their
    origins, so the dynamics take the same steps however densely the stroke was sampled (an arm
    logs a pose every control cycle, a plan one every few millimetres; rests add nothing)."""
    origins = poses[:, :3, 3]
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(origins, axis=0), axis=1))])
    if arc[-1] <= 0.0:
        return np.array(poses[:1], dtype=np.float64)
    s = np.linspace(0.0, arc[-1], int(np.ceil(arc[-1] / step_m)) + 1)
    i = np.clip(np.searchsorted(arc, s, side="right") - 1, 0, len(poses) - 2)
    u = ((s - arc[i]) / np.maximum(arc[i + 1] - arc[i], 1e-15))[:, None]
    a, b = poses[i], poses[i + 1]
    y = (1 - u) * a[:, :3, 1] + u * b[:, :3, 1]
    z = (1 - u) * a[:, :3, 2] + u * b[:, :3, 2]
    x = np.cross(y, z)
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    z = np.cross(x, y / np.linalg.norm(y, axis=1, keepdims=True))
    out = np.tile(np.eye(4), (len(s), 1, 1))
    out[:, :3, 3] = (1 - u) * a[:, :3, 3] + u * b[:, :3, 3]
    out[:, :3, 0], out[:, :3, 1], out[:, :3, 2] = x, np.cross(z, x), z
    return out


def leading_face(poses: np.ndarray) -> np.ndarray:
    """The poses turned by pi about their teeth (x, y negated) wherever the comb moves against its
    y axis: a comb is symmetric, so the face that leads is the one moving forward. Poses that move
    mostly along their teeth (an approach) keep the turn of the pose before them."""
    out = np.array(poses, dtype=np.float64)
    flip = False
    for k in range(1, len(out)):
        step = out[k, :3, 3] - out[k - 1, :3, 3]
        along = float(step @ out[k, :3, 1])
        if abs(along) > 0.5 * np.linalg.norm(step):
            flip = along < 0.0
        if flip:
            out[k, :3, :2] *= -1.0
    return out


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
    poses = leading_face(resample_poses(poses_head))
    # Only strands that come near the stroke can be caught.
    reach = width_m / 2 + tooth_m + BODY_M + 0.01
    lo, hi = poses[:, :3, 3].min(0) - reach, poses[:, :3, 3].max(0) + reach
    near = np.nonzero(((strands.points >= lo) & (strands.points <= hi)).all(-1).any(-1))[0]
    pts, rest = strands.points[near].copy(), strands.rest_len[near]
    touched = np.zeros(len(near), bool)
    catches = 0
    for k in range(1, len(poses)):
        R, o = poses[k][:3, :3], poses[k][:3, 3]
        move = o - poses[k - 1][:3, 3]
        step = np.linalg.norm(move)
        if abs(move @ R[:, 2]) > ALONG_TEETH * step:
            continue  # the teeth slide between the strands: an approach or a retreat catches nothing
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
