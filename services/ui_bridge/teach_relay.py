"""The Teach mode between the page and the segmenter: page messages checked and turned into
TeachRequests, teach/frame and teach/state turned into what the page draws.

Masks travel to and from the page as PNG data URLs (white = hair), the frame as a JPEG one: the
page edits the mask in a canvas at the frame's own resolution.
"""

from __future__ import annotations

import base64
import math

import cv2
import numpy as np

from common.messages import TEACH_OPS, TeachFrame, TeachRequest, TeachState
from services.ui_bridge.mask_overlay import encode_jpeg

MAX_MASK_PNG_BYTES = 2_000_000
NEEDS_MASK = ("correct", "suggest")
COMB_GOES_ON = "This machine keeps the live rate while it trains: combing works meanwhile."
COMB_WAITS = ("Combing waits while the segmenter learns: this machine cannot train and find the hair at the live rate. "
              "Cancel the training in Teach to comb now.")


def png_data_url(mask: np.ndarray) -> str:
    ok, png = cv2.imencode(".png", mask.astype(np.uint8) * 255)
    if not ok:
        raise ValueError("could not encode the mask")
    return "data:image/png;base64," + base64.b64encode(png.tobytes()).decode()


def jpeg_data_url(rgb: np.ndarray) -> str:
    return "data:image/jpeg;base64," + base64.b64encode(encode_jpeg(np.ascontiguousarray(rgb[..., ::-1]))).decode()


def mask_from_data_url(url: str, shape: tuple[int, int]) -> np.ndarray:
    """(H, W) bool from a page's PNG data URL; ValueError naming what is wrong."""
    if not isinstance(url, str) or not url.startswith("data:image/png;base64,"):
        raise ValueError("the mask must be a PNG data URL")
    data = base64.b64decode(url.split(",", 1)[1], validate=True)
    if len(data) > MAX_MASK_PNG_BYTES:
        raise ValueError("the mask PNG is too large")
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise ValueError("the mask is not a readable PNG")
    if image.ndim == 3:  # a canvas's export is RGBA: white and opaque is hair
        opaque = image[..., 3] > 127 if image.shape[2] == 4 else True
        image = np.where(opaque, image[..., :3].max(axis=2), 0)
    if image.shape != shape:
        raise ValueError(f"the mask is {image.shape[1]}x{image.shape[0]}, the frame {shape[1]}x{shape[0]}")
    return image > 127


def teach_request(msg: dict, profile: str, frame_shapes: dict[str, tuple[int, int]], request_id: str) -> TeachRequest:
    """The TeachRequest of a page's {"type": "teach", "op": ...} message; ValueError if it is not one.
    frame_shapes: the size of each taught frame the page was sent (its masks must match)."""
    op = msg.get("op")
    if op not in TEACH_OPS:
        raise ValueError(f"unknown teach op {op!r}")
    fields: dict = {"request_id": request_id, "op": op, "profile": profile}
    if op == "capture":
        seq = msg.get("frame_seq")
        if not isinstance(seq, int) or seq < 0:
            raise ValueError("capture needs the frame_seq of the frame on show")
        fields["frame_seq"] = seq
    if op in (*NEEDS_MASK, "forget", "open"):
        frame_id = str(msg.get("frame_id", ""))[:64]
        if op in NEEDS_MASK and frame_id not in frame_shapes:
            raise ValueError(f"no taught frame {frame_id!r} was shown on this page")
        fields["frame_id"] = frame_id
    if op in NEEDS_MASK:
        fields["mask"] = mask_from_data_url(msg.get("mask_png"), frame_shapes[fields["frame_id"]]).astype(np.uint8)
    return TeachRequest(**fields)


def frame_message(frame: TeachFrame) -> dict:
    out = {"type": "teach_frame", "kind": frame.kind, "frame_id": frame.frame_id, "request_id": frame.request_id,
           "w": int(frame.rgb.shape[1]), "h": int(frame.rgb.shape[0]), "rgb": jpeg_data_url(frame.rgb),
           "mask": png_data_url(frame.mask)}
    if frame.kind == "before_after":
        out["after"] = png_data_url(frame.after)
    return out


def state_message(state: TeachState | None) -> dict:
    if state is None:
        return {"type": "teach", "known": False}
    iou = {k: (round(v, 3) if v >= 0 and math.isfinite(v) else None) for k, v in
           (("iou_before", state.iou_before), ("iou_after", state.iou_after))}
    return {"type": "teach", "known": True, "profile": state.profile, "weights": state.weights, "frames": state.frames,
            "corrected": state.corrected, "status": state.status, "progress": round(state.progress, 3),
            "can_restore": state.can_restore, "comb_ok": state.comb_ok, "message": state.message,
            "comb_note": COMB_WAITS if not state.comb_ok else COMB_GOES_ON if state.status == "training" else ""} | iou
