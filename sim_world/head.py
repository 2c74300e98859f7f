"""The analytic head: cranium, face, nose, ears, neck and shoulders as a smooth signed distance field.

Head frame: origin at the head centre (between the ears), x forward out of the face, y to the
person's left, z up; metres. `T_base_head` (4x4) maps head-frame points into the base frame.
A signed distance (positive outside) gives exact depth by sphere tracing (raymarch.py), strand
collisions (strands.py, combing.py) and the comb contact force (contact.py) from one shape.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.jaco.safety_settings import DEFAULT_HEAD_CENTRE_M

# The simulated person sits where the default [safety] config expects the head.
DEFAULT_CENTRE_M = DEFAULT_HEAD_CENTRE_M
SKIN, CLOTH = 0, 1  # material ids returned by Head.material


@dataclass(frozen=True)
class HeadParams:
    """Size and pose of the head. `scale` multiplies every length; `width` the left-right size."""

    centre_m: tuple[float, float, float] = DEFAULT_CENTRE_M
    yaw_rad: float = 0.0
    pitch_rad: float = 0.0
    roll_rad: float = 0.0
    scale: float = 1.0
    width: float = 1.0

    @classmethod
    def sample(cls, rng: np.random.Generator) -> HeadParams:
        """A random adult head near the default pose (size +-8 %, turned up to ~10 degrees)."""
        c = np.array(DEFAULT_CENTRE_M) + rng.normal(0.0, [0.02, 0.02, 0.015])
        return cls(
            centre_m=(float(c[0]), float(c[1]), float(c[2])),
            yaw_rad=float(rng.normal(0.0, 0.08)),
            pitch_rad=float(rng.normal(0.0, 0.05)),
            roll_rad=float(rng.normal(0.0, 0.03)),
            scale=float(rng.uniform(0.92, 1.08)),
            width=float(rng.uniform(0.94, 1.06)),
        )

    def pose(self) -> np.ndarray:
        """T_base_head (4x4): rotation z-y-x (yaw, pitch, roll) then translation to the centre."""
        return rigid(self.yaw_rad, self.pitch_rad, self.roll_rad, np.array(self.centre_m))


def rigid(yaw: float, pitch: float, roll: float, t: np.ndarray) -> np.ndarray:
    """4x4 transform with R = Rz(yaw) Ry(pitch) Rx(roll) and translation t."""
    cy, sy, cp, sp, cr, sr = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch), np.cos(roll), np.sin(roll)
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    T = np.eye(4)
    T[:3, :3] = Rz @ Ry @ Rx
    T[:3, 3] = t
    return T


def _ellipsoid(
    x: np.ndarray, y: np.ndarray, z: np.ndarray, c: tuple[float, float, float], r: tuple[float, float, float]
) -> np.ndarray:
    """Approximate signed distance to an axis-aligned ellipsoid (exact on the surface).

    Works on coordinate arrays rather than (N, 3) rows: this runs ~10x per pixel per frame."""
    ax, ay, az = (x - c[0]) / r[0], (y - c[1]) / r[1], (z - c[2]) / r[2]
    k0 = np.sqrt(ax * ax + ay * ay + az * az)
    k1 = np.sqrt((ax / r[0]) ** 2 + (ay / r[1]) ** 2 + (az / r[2]) ** 2)
    return k0 * (k0 - 1.0) / np.maximum(k1, 1e-9)


def _capsule(
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    a: tuple[float, float, float],
    b: tuple[float, float, float],
    radius: float,
) -> np.ndarray:
    bx, by, bz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    px, py, pz = x - a[0], y - a[1], z - a[2]
    h = np.clip((px * bx + py * by + pz * bz) / (bx * bx + by * by + bz * bz), 0.0, 1.0)
    return np.sqrt((px - h * bx) ** 2 + (py - h * by) ** 2 + (pz - h * bz) ** 2) - radius


def _smin(a: np.ndarray, b: np.ndarray, k: float) -> np.ndarray:
    """Smooth minimum (blends two shapes over a distance ~k)."""
    h = np.clip(0.5 + 0.5 * (b - a) / k, 0.0, 1.0)
    return b + (a - b) * h - k * h * (1.0 - h)


# Hairline height (head-frame z, metres) against |azimuth| around the head (0 = forehead).
_HAIRLINE_AZ = np.radians([0, 40, 62, 78, 88, 100, 115, 130, 180])
_HAIRLINE_Z = np.array([0.052, 0.048, 0.040, 0.010, -0.015, 0.018, 0.002, -0.045, -0.070])


NECK_CAPSULE = ((-0.018, 0.0, -0.06), (-0.022, 0.0, -0.26), 0.056)  # ends and radius, unit head frame (m)
HEAD_PARTS_REACH_M = 0.155  # every ellipsoid of `Head._parts` (skull, face, jaw, nose, ears) lies this near its centre


class Head:
    """The head shape for one HeadParams; all methods take and return head-frame arrays."""

    def __init__(self, params: HeadParams = HeadParams()) -> None:
        self.params = params
        self.T_base_head = params.pose()
        s = params.scale
        self._s = s
        self._w = np.array([1.0, params.width, 1.0])

    def _parts(self, p: np.ndarray, torso: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
        """(head-and-neck distance, torso distance or None) of (N, 3) points."""
        s, w = self._s, self._w
        # Model the unit head, then scale distances back (approximate for width != 1).
        x, y, z = p[:, 0] / s, p[:, 1] / (s * w[1]), p[:, 2] / s
        ya = np.abs(y)  # both ears, both shoulders from one
        head = _smin(
            _ellipsoid(x, y, z, (-0.012, 0.0, 0.018), (0.098, 0.077, 0.100)),
            _ellipsoid(x, y, z, (0.030, 0.0, -0.045), (0.072, 0.060, 0.088)),
            0.03,
        )
        head = _smin(head, _ellipsoid(x, y, z, (0.045, 0.0, -0.095), (0.050, 0.045, 0.040)), 0.02)
        head = _smin(head, _ellipsoid(x, y, z, (0.090, 0.0, -0.032), (0.022, 0.011, 0.024)), 0.012)
        head = _smin(head, _ellipsoid(x, ya, z, (-0.008, 0.076, -0.012), (0.016, 0.010, 0.030)), 0.006)
        head = _smin(head, _capsule(x, y, z, *NECK_CAPSULE), 0.025)
        k = s * min(1.0, w[1])
        if not torso:
            return head * k, None
        body = _smin(
            _capsule(x, ya, z, (-0.03, 0.0, -0.255), (-0.03, 0.16, -0.29), 0.065),
            _ellipsoid(x, y, z, (-0.03, 0.0, -0.40), (0.115, 0.20, 0.16)),
            0.04,
        )
        return head * k, body * k

    def sdf(self, p: np.ndarray) -> np.ndarray:
        """Signed distance in metres (positive outside) of (N, 3) head-frame points."""
        head, torso = self._parts(p)
        return _smin(head, torso, 0.03)

    def scalp_sdf(self, p: np.ndarray) -> np.ndarray:
        """Signed distance to the head and neck only (no torso): what a comb on the hair meets."""
        return self._parts(p, torso=False)[0]

    def material(self, p: np.ndarray) -> np.ndarray:
        """Material id (SKIN or CLOTH) of surface points."""
        head, torso = self._parts(p)
        return np.where(torso < head - 0.01, CLOTH, SKIN)

    def normal(self, p: np.ndarray, eps: float = 5e-4, scalp_only: bool = False) -> np.ndarray:
        """Outward unit normals (N, 3), by central differences of the distance field (of the head
        and neck alone if scalp_only), all six probes in one evaluation."""
        offsets = np.concatenate([np.eye(3), -np.eye(3)]) * eps
        probes = (p[None, :, :] + offsets[:, None, :]).reshape(-1, 3)
        d = (self.scalp_sdf(probes) if scalp_only else self.sdf(probes)).reshape(6, len(p))
        g = (d[:3] - d[3:]).T
        return g / np.maximum(np.linalg.norm(g, axis=-1, keepdims=True), 1e-12)

    def project_to_surface(self, p: np.ndarray, iterations: int = 4) -> np.ndarray:
        """Move points onto the zero level set along the field's gradient."""
        for _ in range(iterations):
            p = p - self.sdf(p)[:, None] * self.normal(p)
        return p

    def above_hairline_m(self, p: np.ndarray) -> np.ndarray:
        """Height (m) of head-frame points above the hairline; positive where hair grows."""
        s = self._s
        az = np.abs(np.arctan2(p[:, 1] / self._w[1], p[:, 0]))
        return p[:, 2] - s * np.interp(az, _HAIRLINE_AZ, _HAIRLINE_Z)

    def crown(self) -> np.ndarray:
        """Head-frame position of the crown (the whorl hair grows away from), on the scalp."""
        c = np.array([[-0.045, 0.0, 0.14]]) * self._s
        return self.project_to_surface(c)[0]
