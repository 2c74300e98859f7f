"""Hair orientation from the gradient structure tensor: the paper's Algorithm 2 ("Find Orientations").

Conventions: theta in [0, pi) radians in image coordinates, the hair running along
(cos theta, sin theta) in (x right, y down) pixel axes; defined modulo pi.

The paper prints theta = 1/2 atan2(J12 + J21, J22 - J11) + pi/2. Checked against ground truth
(ALGORITHMS.md), that is right only if J11 holds the derivative along image *rows*; with
J11 = <I_x I_x> (x = columns) it mirrors every orientation about the image diagonals
(theta -> pi/2 - theta). This module uses the unambiguous form: the hair runs perpendicular to the
dominant gradient direction, theta = 1/2 atan2(2 J12, J11 - J22) + pi/2 with J11 = <I_x I_x>,
J12 = <I_x I_y>, J22 = <I_y I_y>, <.> the K_E x K_E box average.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from services.planner.row_strips import BufferPool, Scratch, default_workers, map_row_strips

# Paper defaults: Sobel aperture of the first derivatives, and the averaging window.
K_DELTA = 3
K_E = 5
# Largest float32 below pi: theta above it is folded to 0 to keep theta in [0, pi).
_BELOW_PI = float(np.nextafter(np.float32(np.pi), np.float32(0)))


@dataclass(frozen=True)
class OrientationField:
    """Per-pixel hair orientation of one image.

    theta: (H, W) float32, radians in [0, pi), image coordinates (x right, y down).
    coherence: (H, W) float32 in [0, 1], (l1 - l2) / (l1 + l2) of the structure tensor's
        eigenvalues: 1 where the texture has one clear direction, 0 where it has none (flat or
        isotropic). Use it as the confidence of theta.
    """

    theta: np.ndarray
    coherence: np.ndarray


def structure_tensor(
    grey: np.ndarray, k_delta: int = K_DELTA, k_e: int = K_E
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return (J11, J12, J22), the K_E box means of (I_x^2, I_x I_y, I_y^2), float32 (H, W) each.

    I_x is the Sobel derivative (aperture k_delta) along columns (x right), I_y along rows (y down).
    """
    return _tensor(np.asarray(grey, np.float32), BufferPool(), k_delta, k_e)


def _tensor(
    img: np.ndarray, buf: BufferPool, k_delta: int, k_e: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    ix = cv2.Sobel(img, cv2.CV_32F, 1, 0, dst=buf.get("ix", img.shape), ksize=k_delta)
    iy = cv2.Sobel(img, cv2.CV_32F, 0, 1, dst=buf.get("iy", img.shape), ksize=k_delta)
    tmp = buf.get("tmp", img.shape)
    window = (k_e, k_e)
    j11 = cv2.blur(cv2.multiply(ix, ix, dst=tmp), window, dst=buf.get("j11", img.shape))
    j12 = cv2.blur(cv2.multiply(ix, iy, dst=tmp), window, dst=buf.get("j12", img.shape))
    j22 = cv2.blur(cv2.multiply(iy, iy, dst=tmp), window, dst=buf.get("j22", img.shape))
    return j11, j12, j22


def _orientation(
    j11: np.ndarray, j12: np.ndarray, j22: np.ndarray, buf: BufferPool
) -> tuple[np.ndarray, np.ndarray]:
    shape = j11.shape
    # The hair's doubled angle is the gradient's plus pi: atan2(-2 J12, J22 - J11).
    c_minus_a = cv2.subtract(j22, j11, dst=buf.get("c_minus_a", shape))
    minus_2b = cv2.multiply(j12, -2.0, dst=buf.get("minus_2b", shape))
    theta = cv2.phase(c_minus_a, minus_2b, angle=buf.get("theta", shape))  # [0, 2 pi]
    theta *= 0.5
    cv2.threshold(theta, _BELOW_PI, 0.0, cv2.THRESH_TOZERO_INV, dst=theta)  # pi -> 0
    spread = cv2.magnitude(c_minus_a, minus_2b, magnitude=buf.get("spread", shape))  # l1 - l2
    energy = cv2.max(cv2.add(j11, j22, dst=buf.get("energy", shape)), 1e-12)  # l1 + l2
    coherence = cv2.divide(spread, energy, dst=buf.get("coherence", shape))
    return theta, cv2.min(coherence, 1.0, dst=coherence)


def orientation_from_tensor(j11: np.ndarray, j12: np.ndarray, j22: np.ndarray) -> OrientationField:
    """Orientation (perpendicular to the dominant eigenvector) and coherence of a tensor field."""
    theta, coherence = _orientation(j11, j12, j22, BufferPool())
    return OrientationField(theta=theta, coherence=coherence)


def reach_px(k_delta: int = K_DELTA, k_e: int = K_E) -> int:
    """How far (px, along rows and columns alike) the field at a pixel looks into the image."""
    return k_delta // 2 + k_e // 2


def find_orientations(
    grey: np.ndarray,
    k_delta: int = K_DELTA,
    k_e: int = K_E,
    workers: int | None = None,
    scratch: Scratch | None = None,
) -> OrientationField:
    """Algorithm 2: the orientation field of a grey (H, W) image (see the module docstring).

    workers, scratch: as in shock_filter. The returned arrays are new (safe to keep).
    """
    if grey.ndim != 2:
        raise ValueError(f"expected a grey (H, W) image, got shape {grey.shape}")
    img = np.asarray(grey, np.float32)
    theta = np.empty(img.shape, np.float32)
    coherence = np.empty(img.shape, np.float32)

    def strip(part: np.ndarray, buf: BufferPool) -> tuple[np.ndarray, np.ndarray]:
        return _orientation(*_tensor(part, buf, k_delta, k_e), buf)

    map_row_strips(
        strip,
        img,
        halo=reach_px(k_delta, k_e),
        outputs=[theta, coherence],
        workers=default_workers() if workers is None else workers,
        scratch=Scratch() if scratch is None else scratch,
    )
    return OrientationField(theta=theta, coherence=coherence)
