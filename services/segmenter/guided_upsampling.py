"""Guided upsampling: the network's hair probability brought to full resolution along the image's
own edges, with the guided filter (He, Sun and Tang, "Guided Image Filtering", colour guide) run
at the network's resolution and its coefficients upsampled (He and Sun's "fast guided filter").

The network sees the hair's box at 192x144, so one of its pixels spans 2-4 frame pixels, and
bilinear upsampling of its probability blurs the outline at that scale (strand tips, the edge
against skin). In each window of the network's resolution the filter fits the probability as an
affine function of the colour, q = a . I + b (ridge eps on a). The coefficients vary smoothly, so
they are upsampled bilinearly and applied to the full-resolution colour, where the outline then
follows the colour edges. On the held-out simulated split it lifted IoU by 0.02-0.03 over
bilinear upsampling (weights/MODEL_CARD.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import torch
import torch.nn.functional as F

from services.segmenter.outline_band import Windows

UPSAMPLINGS = ("guided", "bilinear")  # the names settings and commands choose by


@dataclass(frozen=True)
class GuidedUpsampling:
    """radius_px: the filter's window half-size at the network's resolution. eps: its ridge
    term (colour in [0, 1]): smaller follows colour edges more closely."""

    radius_px: int = 8
    eps: float = 1e-4

    def __post_init__(self) -> None:
        if self.radius_px < 1 or self.eps <= 0.0:
            raise ValueError(f"radius_px must be >= 1 and eps > 0, got {self.radius_px}, {self.eps}")


def upsampling_named(name: str) -> GuidedUpsampling | None:
    """The upsampling a setting names: the guided one with its defaults, or None (bilinear)."""
    if name not in UPSAMPLINGS:
        raise ValueError(f"upsampling must be one of {UPSAMPLINGS}, got {name!r}")
    return GuidedUpsampling() if name == "guided" else None


def _ridge_fit(mean, guide: list, p, eps: float) -> tuple[list, object]:
    """Per-pixel coefficients ([a_r, a_g, a_b], b) of the ridge fit q = a . guide + b of `p` over
    the windows that `mean` averages, before their own window average. `guide`: the three colour
    channels. Elementwise arithmetic only, so numpy arrays (inference) and torch tensors
    (training) share it."""
    mean_i = [mean(g) for g in guide]
    mean_p = mean(p)
    x, y, z = (mean(g * p) - m * mean_p for g, m in zip(guide, mean_i, strict=True))
    # The colour covariance, symmetric 3x3 per pixel, plus eps on its diagonal.
    rr, rg, rb, gg, gb, bb = (
        mean(guide[i] * guide[j]) - mean_i[i] * mean_i[j] for i, j in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))
    )
    rr, gg, bb = rr + eps, gg + eps, bb + eps
    # Its inverse by cofactors (per pixel; it is positive definite, so never singular).
    c_rr, c_rg, c_rb = gg * bb - gb * gb, gb * rb - rg * bb, rg * gb - gg * rb
    c_gg, c_gb, c_bb = rr * bb - rb * rb, rb * rg - rr * gb, rr * gg - rg * rg
    det = rr * c_rr + rg * c_rg + rb * c_rb
    a = [(c_rr * x + c_rg * y + c_rb * z) / det, (c_rg * x + c_gg * y + c_gb * z) / det,
         (c_rb * x + c_gb * y + c_bb * z) / det]
    return a, mean_p - sum(ai * mi for ai, mi in zip(a, mean_i, strict=True))


def guided_coefficients(guide: np.ndarray, p: np.ndarray, radius_px: int, eps: float) -> tuple[np.ndarray, np.ndarray]:
    """Window-averaged coefficients (a (h, w, 3), b (h, w)) of q = a . guide + b that fit `p`
    (h, w) float32 from `guide` (h, w, 3) float32 in [0, 1] in every (2r + 1)^2 window."""
    size = (2 * radius_px + 1, 2 * radius_px + 1)

    def mean(x: np.ndarray) -> np.ndarray:
        return cv2.boxFilter(x, -1, size, borderType=cv2.BORDER_REFLECT)

    a, b = _ridge_fit(mean, [guide[..., i] for i in range(3)], p, eps)
    return mean(np.stack(a, -1)), mean(b)


def guided_upsample(
    small_p: np.ndarray, small_rgb: np.ndarray, crop_rgb: np.ndarray, params: GuidedUpsampling,
    windows: Windows | None = None,
) -> np.ndarray:
    """The probability `small_p` (h, w) of the image `crop_rgb` (H, W, 3) uint8 at full
    resolution, float32 clipped to [0, 1]: (H, W), or (N, S, S) at the pixels of `windows` of the
    box (outline_band.py). `small_rgb` (h, w, 3) uint8 is what the network saw (the crop shrunk to
    its input)."""
    where = windows or Windows.whole(crop_rgb.shape[:2])
    guide = small_rgb.astype(np.float32) / 255.0
    a, b = guided_coefficients(guide, small_p.astype(np.float32), params.radius_px, params.eps)
    coefficients = where.resample(np.concatenate([a, b[..., None]], -1))  # (N, S, S, 4): one pass
    colour = where.take(crop_rgb).astype(np.float32) / 255.0
    full = np.einsum("nhwc,nhwc->nhw", coefficients[..., :3], colour) + coefficients[..., 3]
    np.clip(full, 0.0, 1.0, out=full)
    return full if windows is not None else full[0]


def guided_upsample_tensor(small_p: torch.Tensor, small_rgb: torch.Tensor, big_rgb: torch.Tensor,
                           params: GuidedUpsampling) -> torch.Tensor:
    """`guided_upsample` for training (training.py), differentiable in `small_p`: probability
    (N, 1, h, w), the network's input (N, 3, h, w) and the finer image (N, 3, H, W), colour float
    in [0, 1] -> (N, 1, H, W), not clipped (a loss needs the gradient a clip would cut). The same
    fit (`_ridge_fit`) with a torch box filter: cv2's is faster at inference, this one trains through."""
    r = params.radius_px

    def mean(x: torch.Tensor) -> torch.Tensor:  # cv2.boxFilter with BORDER_REFLECT, separably
        x = torch.cat([x[..., :r, :].flip(-2), x, x[..., -r:, :].flip(-2)], -2)
        x = torch.cat([x[..., :r].flip(-1), x, x[..., -r:].flip(-1)], -1)
        return F.avg_pool2d(F.avg_pool2d(x, (2 * r + 1, 1), stride=1), (1, 2 * r + 1), stride=1)

    a, b = _ridge_fit(mean, [small_rgb[:, i : i + 1] for i in range(3)], small_p, params.eps)
    coefficients = F.interpolate(mean(torch.cat([*a, b], 1)), size=big_rgb.shape[-2:], mode="bilinear", align_corners=False)
    return (coefficients[:, :3] * big_rgb).sum(1, keepdim=True) + coefficients[:, 3:]
