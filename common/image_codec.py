"""Image compression for links between machines: JPEG for colour, lossless PNG for masks and depth."""

from __future__ import annotations

import cv2
import numpy as np

JPEG_QUALITY = 90
PNG_LEVEL = 1  # fastest zlib level: depth compresses ~3x already, higher levels cost ms per frame


def compress(image: np.ndarray, encoding: str) -> bytes:
    if encoding == "jpeg":
        if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
            raise ValueError("jpeg takes (H, W, 3) uint8 RGB")
        ok, buf = cv2.imencode(".jpg", cv2.cvtColor(image, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
    elif encoding == "png":
        if image.dtype not in (np.uint8, np.uint16) or image.ndim != 2:
            raise ValueError("png takes (H, W) uint8 or uint16")
        ok, buf = cv2.imencode(".png", image, [cv2.IMWRITE_PNG_COMPRESSION, PNG_LEVEL])
    else:
        raise ValueError(f"unknown image encoding {encoding!r} (jpeg, png)")
    if not ok:
        raise ValueError(f"{encoding} encoding failed")
    return buf.tobytes()


def decompress(data: bytes, encoding: str) -> np.ndarray:
    buf = np.frombuffer(data, dtype=np.uint8)
    if encoding == "jpeg":
        image = cv2.imdecode(buf, cv2.IMREAD_COLOR)
        if image is None:
            raise ValueError("corrupt jpeg")
        return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)
    if encoding == "png":
        image = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
        if image is None or image.ndim != 2:
            raise ValueError("corrupt or non-single-channel png")
        return image
    raise ValueError(f"unknown image encoding {encoding!r} (jpeg, png)")
