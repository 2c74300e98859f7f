"""The live view the page shows: the camera frame with the hair mask tinted on it, as a JPEG.

Composed on the server because the bridge already holds both images and one JPEG per frame is the
cheapest thing to send and decode (a separate PNG mask and in-browser blending would double the
decoding work of a slow tablet). Only the mask's bounding box is blended, and the outline is drawn
solid so the hair's edge reads at arm's length. Measured: `python -m benchmarks.ui`
(row `compose + jpeg`).
"""

from __future__ import annotations

import cv2
import numpy as np

TINT_RGB = (0, 200, 255)  # cyan: far from every hair colour and from skin tones
TINT_ALPHA = 0.3  # enough to see the mask, little enough to see the hair's flow through it
JPEG_QUALITY = 80
_EDGE_KERNEL = np.ones((3, 3), np.uint8)


def compose_view_bgr(rgb: np.ndarray, mask: np.ndarray | None) -> np.ndarray:
    """The frame as BGR (OpenCV's order, ready to encode) with the mask (1 = hair) tinted and outlined.

    rgb: (H, W, 3) uint8; mask: (H, W) uint8 of the same size, or None for no overlay."""
    bgr = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
    if mask is None:
        return bgr
    if mask.shape != rgb.shape[:2]:
        raise ValueError(f"mask {mask.shape} does not match frame {rgb.shape[:2]}")
    x, y, w, h = cv2.boundingRect(mask)
    if w == 0 or h == 0:
        return bgr
    x0, y0 = max(x - 1, 0), max(y - 1, 0)  # one pixel more: the outline may touch the box
    x1, y1 = min(x + w + 1, mask.shape[1]), min(y + h + 1, mask.shape[0])
    roi, m = bgr[y0:y1, x0:x1], mask[y0:y1, x0:x1]
    tint_bgr = np.array(TINT_RGB[::-1], np.uint8)
    solid = np.empty_like(roi)
    solid[:] = tint_bgr
    blended = cv2.addWeighted(roi, 1.0 - TINT_ALPHA, solid, TINT_ALPHA, 0.0)
    cv2.copyTo(blended, m, roi)
    edge = cv2.morphologyEx(m, cv2.MORPH_GRADIENT, _EDGE_KERNEL)
    roi[edge.astype(bool)] = tint_bgr
    return bgr


def encode_jpeg(bgr: np.ndarray, quality: int = JPEG_QUALITY) -> bytes:
    ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise ValueError("JPEG encoding failed")
    return buf.tobytes()
