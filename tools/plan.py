"""`hairbot plan`: plan one stroke offline from image files.

    hairbot plan --rgb RGB.png --mask MASK.png [--depth DEPTH.png --camera CAMERA.json]
                 --start X,Y [--method image|straight|mesh] [--flip] --out PATH.json
                 [--orientation-out THETA.npy]

MASK.png: nonzero = hair. DEPTH.png: uint16, scaled to metres by CAMERA.json's "depth_scale".
CAMERA.json: {"K": 3x3, "width": W, "height": H, "T_base_cam": 4x4, "depth_scale": 0.001}.
PATH.json: {"points": [[x, y], ...] px, "method", "params", "stop_reason", "start",
"elapsed_ms", and for the mesh method "points_3d": [[x, y, z], ...] m (base frame)}.
THETA.npy: the float32 (H, W) orientation field, radians in [0, pi), image coordinates.
On a start that cannot be planned (off the hair, off the image, no depth...) it prints the
reason and exits 1 without writing any file.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2
import numpy as np

from services.planner.frame_planner import METHODS, DepthView, FramePlanner
from services.planner.plan_result import PlanError, PlanResult

EXIT_NO_PATH = 1
EXIT_BAD_INPUT = 2


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("plan", help="plan one stroke from image files", description=__doc__)
    p.add_argument("--rgb", required=True, type=Path, help="colour image (PNG/JPEG)")
    p.add_argument("--mask", required=True, type=Path, help="hair mask image, nonzero = hair")
    p.add_argument("--depth", type=Path, help="uint16 depth PNG (needs --camera)")
    p.add_argument("--camera", type=Path, help="camera JSON: K, width, height, T_base_cam, depth_scale")
    p.add_argument("--start", required=True, type=_parse_start, help="start pixel X,Y")
    p.add_argument("--method", choices=METHODS, default="image")
    p.add_argument("--flip", action="store_true", help="go the other way along the flow")
    p.add_argument("--out", required=True, type=Path, help="PATH.json to write")
    p.add_argument("--orientation-out", type=Path, help="THETA.npy to write (float32 radians)")
    p.set_defaults(func=run_plan)


def _parse_start(text: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y in pixels, got {text!r}") from None
    return x, y


def _read_image(path: Path, flags: int) -> np.ndarray:
    image = cv2.imread(str(path), flags)
    if image is None:
        raise ValueError(f"cannot read image {path}")
    return image


def _read_depth(depth_path: Path, camera_path: Path) -> DepthView:
    camera = json.loads(camera_path.read_text())
    depth = _read_image(depth_path, cv2.IMREAD_UNCHANGED)
    if depth.dtype != np.uint16 or depth.ndim != 2:
        raise ValueError(f"{depth_path}: expected a one-channel uint16 depth image")
    size = (camera.get("width"), camera.get("height"))
    if size != (depth.shape[1], depth.shape[0]):
        raise ValueError(f"{camera_path} is for {size[0]}x{size[1]}, the depth image is not")
    t = camera.get("T_base_cam")
    return DepthView(
        depth_m=depth.astype(np.float32) * float(camera.get("depth_scale", 0.001)),
        k=np.array(camera["K"], np.float64).reshape(3, 3),
        t_base_cam=None if t is None else np.array(t, np.float64).reshape(4, 4),
    )


def _result_json(result: PlanResult, start: tuple[float, float]) -> dict:
    out = {
        "points": result.points.tolist(),
        "method": result.method,
        "params": result.params,
        "stop_reason": result.stop_reason,
        "start": list(start),
        "elapsed_ms": result.elapsed_s * 1e3,
    }
    if result.points_3d is not None:
        out["points_3d"] = result.points_3d.tolist()
    return out


def run_plan(args: argparse.Namespace) -> int:
    try:
        if (args.depth is None) != (args.camera is None):
            raise ValueError("--depth and --camera go together")
        rgb = cv2.cvtColor(_read_image(args.rgb, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
        mask = _read_image(args.mask, cv2.IMREAD_GRAYSCALE)
        depth = None if args.depth is None else _read_depth(args.depth, args.camera)
        planner = FramePlanner(rgb, mask, depth)
    except (ValueError, OSError, KeyError) as exc:
        print(f"hairbot plan: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        result = planner.plan(args.start, method=args.method, flip=args.flip)
    except PlanError as exc:
        print(f"hairbot plan: no path ({exc.reason}): {exc}", file=sys.stderr)
        return EXIT_NO_PATH
    args.out.write_text(json.dumps(_result_json(result, args.start), indent=1))
    if args.orientation_out is not None:
        np.save(args.orientation_out, planner.orientation.theta)
    print(
        f"{result.method}: {len(result.points)} points, {result.length_px:.0f} px, "
        f"stopped: {result.stop_reason} -> {args.out}"
    )
    return 0
