"""Coherence-enhancing shock filter (Weickert 2003): the paper's Algorithm 1 ("Coherence Filter").

Each iteration sharpens the image across the hair and leaves it smooth along it: where the image
is concave across the flow (second derivative along the dominant gradient direction e, I_vv < 0:
the crest of a bright strand) a pixel takes the maximum of its K_m x K_m neighbourhood; where it is
convex (a dark gap) it takes the minimum. The result is blended with the image:
I_{t+1} = C_blend * I_t + (1 - C_blend) * I'_t, as the paper prints it.

The paper's text says "max if I_vv > 0"; that is the sign of an inverse (blurring) shock filter.
Weickert's filter and OpenCV's coherence sample take the max where I_vv < 0, and so does this
module; ALGORITHMS.md has the measurement of both signs against ground truth.

Two implementations of the same filter, equal to the last bit (tested):
- `shock_filter`: fast. The dominant eigenvector is never formed: only the sign of I_vv matters,
  and with the window-summed structure tensor (a, b; b, c) and r = sqrt((a - c)^2 + 4 b^2),
  2 r I_vv = (r + a - c) I_xx + (r - a + c) I_yy + 4 b I_xy. Runs on row strips in threads, with
  reusable scratch memory (see row_strips).
- `shock_filter_reference`: the straightforward form, eigenvectors from
  cv2.cornerEigenValsAndVecs and one OpenCV call per step, kept to check against and to time beside.
"""

from __future__ import annotations

import cv2
import numpy as np

from services.planner.row_strips import BufferPool, Scratch, default_workers, map_row_strips

# Paper defaults.
K_DELTA = 7  # Sobel aperture of the second derivatives
K_E = 11  # window of the structure tensor whose dominant eigenvector is e
K_M = 3  # erosion / dilation window
C_BLEND = 0.9  # weight of the previous image in each iteration's blend
ITERATIONS = 3
# Sobel aperture of the first derivatives inside the K_e window (cornerEigenValsAndVecs' ksize).
K_GRADIENT = 3


def _check_grey(image: np.ndarray) -> None:
    if image.ndim != 2:
        raise ValueError(f"expected a grey (H, W) image, got shape {image.shape}")


def _shock_step(
    img: np.ndarray, concave: np.ndarray, k_m: int, c_blend: float, buf: BufferPool
) -> np.ndarray:
    """Max where `concave` (uint8, nonzero = concave), min elsewhere, blended into `img`."""
    kernel = np.ones((k_m, k_m), np.uint8)
    shocked = cv2.erode(img, kernel, dst=buf.get("min", img.shape))
    cv2.copyTo(cv2.dilate(img, kernel, dst=buf.get("max", img.shape)), concave, shocked)
    return cv2.addWeighted(img, c_blend, shocked, 1.0 - c_blend, 0.0, dst=buf.get("out", img.shape))


def _concave_mask(img: np.ndarray, buf: BufferPool, k_delta: int, k_e: int) -> np.ndarray:
    """uint8 mask, 255 where I_vv < 0; every intermediate written into `buf`."""
    f = {name: buf.get(name, img.shape) for name in ("ix", "iy", "ixy", "tmp", "a", "b2", "c")}
    box = (k_e, k_e)
    cv2.Sobel(img, cv2.CV_32F, 1, 0, dst=f["ix"], ksize=K_GRADIENT)
    cv2.Sobel(img, cv2.CV_32F, 0, 1, dst=f["iy"], ksize=K_GRADIENT)
    # Window sums, not means: the sign test is scale-free. b2 holds 2 b.
    cv2.boxFilter(cv2.multiply(f["ix"], f["ix"], dst=f["tmp"]), -1, box, dst=f["a"], normalize=False)
    cv2.multiply(f["ix"], f["iy"], dst=f["tmp"], scale=2.0)
    cv2.boxFilter(f["tmp"], -1, box, dst=f["b2"], normalize=False)
    cv2.boxFilter(cv2.multiply(f["iy"], f["iy"], dst=f["tmp"]), -1, box, dst=f["c"], normalize=False)
    a_minus_c = cv2.subtract(f["a"], f["c"], dst=f["a"])
    r = cv2.magnitude(a_minus_c, f["b2"], magnitude=f["c"])
    ixx = cv2.Sobel(img, cv2.CV_32F, 2, 0, dst=f["ix"], ksize=k_delta)
    iyy = cv2.Sobel(img, cv2.CV_32F, 0, 2, dst=f["iy"], ksize=k_delta)
    twice_ixy = cv2.Sobel(img, cv2.CV_32F, 1, 1, dst=f["ixy"], ksize=k_delta, scale=2.0)
    # 2 r I_vv, accumulated in place.
    ivv = cv2.multiply(cv2.add(r, a_minus_c, dst=f["tmp"]), ixx, dst=f["tmp"])
    cv2.accumulateProduct(cv2.subtract(r, a_minus_c, dst=f["ix"]), iyy, ivv)
    cv2.accumulateProduct(f["b2"], twice_ixy, ivv)
    return cv2.compare(ivv, 0.0, cv2.CMP_LT, dst=buf.get("concave", img.shape, np.uint8))


def _halo(k_delta: int, k_e: int, k_m: int) -> int:
    """Rows of context one iteration reads around an output row (see row_strips)."""
    return max(K_GRADIENT // 2 + k_e // 2, k_delta // 2) + k_m // 2


def reach_px(k_delta: int = K_DELTA, k_e: int = K_E, k_m: int = K_M, iterations: int = ITERATIONS) -> int:
    """How far (px, along rows and columns alike: every kernel is square) the filter's output at a
    pixel looks into its input."""
    return iterations * _halo(k_delta, k_e, k_m)


def shock_filter(
    grey: np.ndarray,
    k_delta: int = K_DELTA,
    k_e: int = K_E,
    k_m: int = K_M,
    c_blend: float = C_BLEND,
    iterations: int = ITERATIONS,
    workers: int | None = None,
    scratch: Scratch | None = None,
) -> np.ndarray:
    """Algorithm 1 on a grey (H, W) image of any real dtype; returns float32 (H, W), same scale.

    Every output pixel lies between the input's minimum and maximum (max, min and convex blends
    only). workers: threads over row strips (default: the CPUs available). scratch: pass the same
    one on every call to reuse memory; the result then lives in it until its next use (copy it
    to keep it).
    """
    _check_grey(grey)
    scratch = Scratch() if scratch is None else scratch
    n_workers = default_workers() if workers is None else workers
    img = scratch.whole.get("shock_a", grey.shape)
    img[...] = grey
    spare = scratch.whole.get("shock_b", grey.shape)

    def iteration(strip: np.ndarray, buf: BufferPool) -> tuple[np.ndarray]:
        return (_shock_step(strip, _concave_mask(strip, buf, k_delta, k_e), k_m, c_blend, buf),)

    for _ in range(iterations):
        map_row_strips(iteration, img, _halo(k_delta, k_e, k_m), [spare], n_workers, scratch)
        img, spare = spare, img
    return img


def shock_filter_reference(
    grey: np.ndarray,
    k_delta: int = K_DELTA,
    k_e: int = K_E,
    k_m: int = K_M,
    c_blend: float = C_BLEND,
    iterations: int = ITERATIONS,
) -> np.ndarray:
    """The same filter, written step by step as Algorithm 1 reads (slower; see module docstring)."""
    _check_grey(grey)
    img = grey.astype(np.float32)
    for _ in range(iterations):
        eigen = cv2.cornerEigenValsAndVecs(img, k_e, K_GRADIENT)  # (l1, l2, x1, y1, x2, y2)
        ex, ey = eigen[..., 2], eigen[..., 3]  # eigenvector of l1, the larger eigenvalue
        ixx = cv2.Sobel(img, cv2.CV_32F, 2, 0, ksize=k_delta)
        ixy = cv2.Sobel(img, cv2.CV_32F, 1, 1, ksize=k_delta)
        iyy = cv2.Sobel(img, cv2.CV_32F, 0, 2, ksize=k_delta)
        ivv = ex * ex * ixx + 2.0 * ex * ey * ixy + ey * ey * iyy
        img = _shock_step(img, (ivv < 0).view(np.uint8), k_m, c_blend, BufferPool())
    return img
