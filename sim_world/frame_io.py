"""Writing and reading simulated frames as files (the `hairbot sim render` / dataset layout).

A frame folder holds: rgb.png (8-bit RGB), depth.png (16-bit, millimetres, 0 = no depth, as the
Kinect gives it), depth_clean.png (16-bit mm, exact), mask.png (8-bit, 255 = hair),
orientation.npy (float32 radians in [0, pi), image axes, NaN off hair), orientation_confidence.npy
(float32 0..1), camera.json (K, width, height, T_base_cam, T_base_head, depth_scale = metres per
depth unit, view, t, and the style and seed that made it) and, optionally, strands.npy (float32
(S, P, 3) strand vertices in the base frame, metres), face.png and clothes.png (8-bit, 255 = the face, the clothes:
face_truth.py).
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from .sim_frame import SimFrame

DEPTH_SCALE_M = 0.001


def write_frame(
    frame: SimFrame, out_dir: Path, meta: dict[str, object] | None = None, strands_base: np.ndarray | None = None,
    face: np.ndarray | None = None, clothes: np.ndarray | None = None,
) -> None:
    """Write `frame` into out_dir (created if needed); `meta` is merged into camera.json; `face`
    and `clothes` (H, W) bool, the true face and clothes, as face.png and clothes.png."""
    out_dir.mkdir(parents=True, exist_ok=True)

    def save(name: str, img: np.ndarray) -> None:
        if not cv2.imwrite(str(out_dir / name), img):
            raise OSError(f"could not write {out_dir / name}")

    save("rgb.png", cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR))
    save("depth.png", frame.depth_mm)
    save("depth_clean.png", frame.depth_clean_mm)
    save("mask.png", frame.hair_mask.astype(np.uint8) * 255)
    np.save(out_dir / "orientation.npy", frame.orientation.astype(np.float32))
    np.save(out_dir / "orientation_confidence.npy", frame.orientation_confidence.astype(np.float32))
    camera = {
        "K": frame.K.tolist(),
        "width": int(frame.rgb.shape[1]),
        "height": int(frame.rgb.shape[0]),
        "T_base_cam": frame.T_base_cam.tolist(),
        "T_base_head": frame.T_base_head.tolist(),
        "depth_scale": DEPTH_SCALE_M,
        "view": frame.view,
        "t": frame.t,
        **(meta or {}),
    }
    (out_dir / "camera.json").write_text(json.dumps(camera, indent=1))
    if strands_base is not None:
        np.save(out_dir / "strands.npy", strands_base.astype(np.float32))
    for name, region in (("face.png", face), ("clothes.png", clothes)):
        if region is not None:
            save(name, region.astype(np.uint8) * 255)


def read_frame(folder: Path) -> SimFrame:
    """Read a frame folder written by write_frame."""
    cam = json.loads((folder / "camera.json").read_text())

    def load(name: str, flags: int) -> np.ndarray:
        img = cv2.imread(str(folder / name), flags)
        if img is None:
            raise FileNotFoundError(folder / name)
        return img

    return SimFrame(
        rgb=cv2.cvtColor(load("rgb.png", cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB),
        depth_mm=load("depth.png", cv2.IMREAD_UNCHANGED),
        depth_clean_mm=load("depth_clean.png", cv2.IMREAD_UNCHANGED),
        hair_mask=load("mask.png", cv2.IMREAD_GRAYSCALE) > 127,
        orientation=np.load(folder / "orientation.npy"),
        orientation_confidence=np.load(folder / "orientation_confidence.npy"),
        K=np.array(cam["K"]),
        T_base_cam=np.array(cam["T_base_cam"]),
        T_base_head=np.array(cam["T_base_head"]),
        t=float(cam["t"]),
        view=str(cam["view"]),
    )
