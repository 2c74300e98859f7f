"""Rasterising strand polylines with a z-buffer against the head, at a supersampled resolution.

Each segment is sampled every <= 1 supersampled pixel; samples hidden by the head are dropped and
the nearest sample per pixel wins (a sort, not a draw loop, so 10^6 samples take ~0.1 s). The
winner's segment gives the pixel its colour, depth and exact ground-truth orientation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DEPTH_STEP_M = 1e-5  # z-buffer depth resolution


@dataclass
class StrandRaster:
    """Supersampled (Hs, Ws) images; `segment` is -1 where no strand is visible."""

    segment: np.ndarray  # int64 flat index s * (P-1) + j of the visible segment
    depth_m: np.ndarray  # float32, inf where no strand
    colour: np.ndarray  # (Hs, Ws, 3) float32 linear RGB, interpolated between the segment's vertices


def rasterise(
    pixels: np.ndarray,
    depth_m: np.ndarray,
    vertex_rgb: np.ndarray,
    occluder_depth_m: np.ndarray,
    scale: int,
) -> StrandRaster:
    """Rasterise strands at `scale` x the camera resolution.

    pixels (S, P, 2): vertex pixel positions at camera resolution; depth_m (S, P): camera z;
    vertex_rgb (S, P, 3); occluder_depth_m (Hs, Ws): depth of the head (inf where none).
    """
    hs, ws = occluder_depth_m.shape
    S, P = depth_m.shape
    p = ((pixels + 0.5) * scale - 0.5).astype(np.float32)  # float32 halves the memory traffic
    a, b = p[:, :-1].reshape(-1, 2), p[:, 1:].reshape(-1, 2)
    z32 = depth_m.astype(np.float32)
    za, zb = z32[:, :-1].reshape(-1), z32[:, 1:].reshape(-1)
    # Drop segments behind the camera or entirely off-screen before sampling them.
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    ok = (np.minimum(za, zb) > 0.1) & (hi[:, 0] >= 0) & (hi[:, 1] >= 0) & (lo[:, 0] < ws) & (lo[:, 1] < hs)
    seg = np.nonzero(ok)[0]
    n = np.ceil(np.linalg.norm(b[seg] - a[seg], axis=1)).astype(np.int64) + 1
    idx = np.repeat(seg, n)
    start = np.repeat(np.cumsum(n) - n, n)
    t = ((np.arange(len(idx)) - start) / np.repeat(np.maximum(n - 1, 1), n)).astype(np.float32)
    xy = a[idx] + t[:, None] * (b[idx] - a[idx])
    z = za[idx] + t * (zb[idx] - za[idx])
    x, y = np.rint(xy[:, 0]).astype(np.int64), np.rint(xy[:, 1]).astype(np.int64)
    inside = (x >= 0) & (x < ws) & (y >= 0) & (y < hs)
    x, y, z, t, idx = x[inside], y[inside], z[inside], t[inside], idx[inside]
    pix = y * ws + x
    visible = z < occluder_depth_m.reshape(-1)[pix] + 5e-4
    pix, z, t, idx = pix[visible], z[visible], t[visible], idx[visible]
    # Nearest sample per pixel: sort by (pixel, depth), keep the first of each pixel.
    key = pix * (1 << 22) + np.minimum(z / DEPTH_STEP_M, (1 << 22) - 1).astype(np.int64)
    order = np.argsort(key, kind="stable")
    pix_sorted = pix[order]
    first = np.ones(len(order), bool)
    first[1:] = pix_sorted[1:] != pix_sorted[:-1]
    win = order[first]
    segment = np.full(hs * ws, -1, np.int64)
    depth = np.full(hs * ws, np.inf, np.float32)
    colour = np.zeros((hs * ws, 3), np.float32)
    w_pix, w_seg, w_t = pix[win], idx[win], t[win, None]
    segment[w_pix] = w_seg
    depth[w_pix] = z[win]
    s_idx, j = w_seg // (P - 1), w_seg % (P - 1)
    colour[w_pix] = (1.0 - w_t) * vertex_rgb[s_idx, j] + w_t * vertex_rgb[s_idx, j + 1]
    return StrandRaster(
        segment=segment.reshape(hs, ws), depth_m=depth.reshape(hs, ws), colour=colour.reshape(hs, ws, 3)
    )
