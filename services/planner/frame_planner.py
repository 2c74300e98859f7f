"""One frame's planning state: the orientation field kept ready, strokes planned on request.

This is the pipeline the `plan` command and the planner service share: RGB -> grey -> shock
filter (Algorithm 1) -> structure tensor orientation (Algorithm 2) -> flow field masked to the
hair, once per frame; then per start point a path (Algorithm 3, or its straighter variant), or
the mesh baseline (built from depth on its first use in the frame).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import cv2
import numpy as np

from common.path_region import points_before
from services.planner.mesh_baseline import HairMesh, build_hair_mesh, plan_mesh_path
from services.planner.path_integrator import FlowField, PathParams, trace_path
from services.planner.path_metrics import cumulative_arc_length_m, hair_surface
from services.planner.plan_result import PlanError, PlanResult
from services.planner.row_strips import Scratch
from services.planner.shock_filter import reach_px as shock_reach_px
from services.planner.shock_filter import shock_filter
from services.planner.structure_tensor import OrientationField, find_orientations
from services.planner.structure_tensor import reach_px as tensor_reach_px

METHODS = ("image", "straight", "mesh")

# One stroke's length on the head. The integrator's 600 px cap is about 0.9 m at the Kinect's
# 0.8 m, and long strokes run out of the arm's reach or into the shoulders. 0.15 m made the most
# clicks into trajectories per metre of hair combed (click study sweep, trajectory/KINEMATICS.md).
DEFAULT_MAX_STROKE_M = 0.15
MAX_LENGTH_M_STOP = "max_length_m"
FACE_STOP = "face"  # the stroke ends before the face

# "image" is the paper's Algorithm 3; "straight" trades some flow alignment for straighter strokes
# (the paper's viewers preferred long straight strokes; ALGORITHMS.md has the measured trade-off).
DEFAULT_PATH_PARAMS: dict[str, PathParams] = {
    "image": PathParams(),
    "straight": PathParams(integrator="rk2", straightness=0.8),
}


@dataclass(frozen=True)
class DepthView:
    """depth_m: (H, W) float32 metres (0 = none); k: 3x3 intrinsics (px); t_base_cam: 4x4 or None."""

    depth_m: np.ndarray
    k: np.ndarray
    t_base_cam: np.ndarray | None = None


@dataclass(frozen=True)
class MeshParams:
    """Mesh baseline settings; see mesh_baseline.build_hair_mesh."""

    stride: int = 4
    max_edge_ratio: float = 4.0
    bottom_band: float = 0.1


def hair_orientations(grey: np.ndarray, hair: np.ndarray, scratch: Scratch) -> OrientationField:
    """Algorithms 1 and 2 (shock filter, then orientations) on the hair's bounding box widened by
    the two filters' reach: at every hair pixel the field is the whole frame's, to the bit (the
    filters are local, and the box meets the frame's edges where the hair does, so borders are
    handled alike), which is all the flow field reads. The hair covers about a quarter of a
    Kinect frame: 6-8 ms of CPU instead of ~28 (simulated frames, 15 Dec). Elsewhere theta and
    coherence are 0 (no orientation)."""
    theta, coherence = np.zeros(grey.shape, np.float32), np.zeros(grey.shape, np.float32)
    rows, cols = np.flatnonzero(hair.any(axis=1)), np.flatnonzero(hair.any(axis=0))
    if len(rows) == 0:
        return OrientationField(theta=theta, coherence=coherence)
    reach = shock_reach_px() + tensor_reach_px()
    box = (slice(max(rows[0] - reach, 0), rows[-1] + reach + 1), slice(max(cols[0] - reach, 0), cols[-1] + reach + 1))
    found = find_orientations(shock_filter(np.ascontiguousarray(grey[box]), scratch=scratch), scratch=scratch)
    theta[box], coherence[box] = found.theta, found.coherence
    return OrientationField(theta=theta, coherence=coherence)


class FramePlanner:
    """Planning state of one frame. rgb: (H, W, 3) uint8 RGB; mask: (H, W), nonzero = hair."""

    def __init__(
        self,
        rgb: np.ndarray,
        mask: np.ndarray,
        depth: DepthView | None = None,
        mesh_params: MeshParams = MeshParams(),
        scratch: Scratch | None = None,
        max_stroke_m: float | None = DEFAULT_MAX_STROKE_M,
        face: np.ndarray | None = None,
    ) -> None:
        """max_stroke_m: image-based strokes end at this length on the hair's surface (needs
        depth; None: no cap). The mesh baseline is the paper's and is not cut. face: (H, W),
        nonzero = the person's face (hair/mask's face region): no stroke starts there, and every
        stroke (the mesh baseline's too) ends before it, whatever the hair mask says."""
        if rgb.ndim != 3 or rgb.shape[2] != 3:
            raise ValueError(f"expected an (H, W, 3) RGB image, got shape {rgb.shape}")
        if mask.shape != rgb.shape[:2]:
            raise ValueError(f"mask shape {mask.shape} differs from the image's {rgb.shape[:2]}")
        if depth is not None and depth.depth_m.shape != mask.shape:
            raise ValueError(f"depth shape {depth.depth_m.shape} differs from the image's {mask.shape}")
        if face is not None and face.shape != mask.shape:
            raise ValueError(f"face shape {face.shape} differs from the image's {mask.shape}")
        self.mask = np.asarray(mask) != 0
        self.face = None if face is None or not np.any(face) else np.asarray(face) != 0
        self.depth = depth
        self.mesh_params = mesh_params
        if max_stroke_m is not None and max_stroke_m <= 0:
            raise ValueError(f"max_stroke_m must be positive or None, got {max_stroke_m}")
        self.max_stroke_m = max_stroke_m
        # Per-frame work (~5 ms), so that a click does not wait for it. Strokes are measured on
        # the smoothed surface: strand-scale depth steps would lengthen them.
        self._surface = None if depth is None or max_stroke_m is None else hair_surface(depth.depth_m, self.mask)
        grey = cv2.cvtColor(np.ascontiguousarray(rgb, np.uint8), cv2.COLOR_RGB2GRAY)
        self.orientation: OrientationField = hair_orientations(grey, self.mask, Scratch() if scratch is None else scratch)
        self.flow = FlowField.from_orientation(self.orientation, self.mask)
        self._mesh: HairMesh | None = None

    def mesh(self) -> HairMesh:
        """The hair mesh of this frame, built on first use."""
        if self._mesh is None:
            if self.depth is None:
                raise PlanError("no_depth", "the mesh method needs a depth image and the camera's K")
            p = self.mesh_params
            self._mesh = build_hair_mesh(
                self.depth.depth_m, self.mask, self.depth.k, self.depth.t_base_cam,
                stride=p.stride, max_edge_ratio=p.max_edge_ratio, bottom_band=p.bottom_band,
            )  # fmt: skip
        return self._mesh

    def _within_max_length(self, points: np.ndarray) -> np.ndarray | None:
        """The leading part of `points` that is at most max_stroke_m long; None: already is."""
        if self._surface is None or self.depth is None or self.max_stroke_m is None:
            return None
        along = cumulative_arc_length_m(points, self._surface, self.depth.k, self.mask)
        if not along[-1] > self.max_stroke_m:  # NaN (no depth under it): keep it
            return None
        return points[: max(int(np.searchsorted(along, self.max_stroke_m, side="right")), 2)]

    def length_m(self, points: np.ndarray) -> float:
        """How long a path of pixels (N, 2) is on the hair's surface, m; NaN without depth under it."""
        if self._surface is None or self.depth is None:
            return float("nan")
        return float(cumulative_arc_length_m(points, self._surface, self.depth.k, self.mask)[-1])

    def _before_face(self, points: np.ndarray, start: tuple[float, float]) -> int:
        """How many leading points of the path (N, 2) px come before it first touches the face,
        each step between them sampled every pixel (a step can be longer than a sliver of face
        is wide); PlanError when that leaves no step."""
        if self.face is None:
            return len(points)
        kept = points_before(self.face, points)
        if kept < 2:
            raise PlanError("no_step_face", f"no stroke from {start}: the hair runs straight onto the face")
        return kept

    def check_start(self, start: tuple[float, float]) -> None:
        """Raise PlanError with the reason a stroke cannot start at pixel `start` (x, y)."""
        h, w = self.mask.shape
        if not self.mask.any():
            raise PlanError("no_hair", "this frame's hair mask is empty")
        col, row = int(round(start[0])), int(round(start[1]))
        if not (0 <= col < w and 0 <= row < h):
            raise PlanError("start_outside_image", f"start {start} is outside the {w}x{h} image")
        if self.face is not None and self.face[row, col]:
            raise PlanError("start_on_face", "that point is on the person's face: pick one on the hair, away from the face")
        if not self.mask[row, col]:
            raise PlanError("start_outside_hair", f"start {start} is not on the hair mask")

    def plan(
        self,
        start: tuple[float, float],
        method: str = "image",
        flip: bool = False,
        crown: tuple[float, float] | None = None,
        path_params: PathParams | None = None,
    ) -> PlanResult:
        """Plan one stroke from `start` (x, y) px. path_params override the method's defaults.

        flip and crown only apply to the image-based methods (the mesh path always goes down).
        Raises PlanError (with .reason) when there is no stroke to plan.
        """
        if method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {method!r}")
        self.check_start(start)
        mesh = self.mesh() if method == "mesh" else None  # per-frame work, not timed per stroke
        began = time.perf_counter()
        if mesh is not None:
            pixels, points = plan_mesh_path(mesh, start)
            if len(pixels) < 2:
                raise PlanError("no_step_reached_bottom", f"{start} is already in the bottom of the hair")
            kept = self._before_face(pixels, start)
            return PlanResult(
                points=pixels[:kept],
                method=method,
                params={**asdict(self.mesh_params), "in_base_frame": mesh.in_base_frame},
                stop_reason="reached_bottom" if kept == len(pixels) else FACE_STOP,
                elapsed_s=time.perf_counter() - began,
                points_3d=points[:kept],
            )
        params = path_params or DEFAULT_PATH_PARAMS[method]
        traced = trace_path(self.flow, start, params, flip=flip, crown=crown)
        if len(traced.points) < 2:
            raise PlanError(
                f"no_step_{traced.stop_reason.value}",
                f"no stroke from {start}: the first step already stops ({traced.stop_reason.value})",
            )
        points, stop_reason = traced.points, traced.stop_reason.value
        kept = self._before_face(points, start)
        if kept < len(points):
            points, stop_reason = points[:kept], FACE_STOP
        capped = self._within_max_length(points)
        if capped is not None:
            points, stop_reason = capped, MAX_LENGTH_M_STOP
        return PlanResult(
            points=points,
            method=method,
            params={**asdict(params), "flip": flip, "max_stroke_m": self.max_stroke_m},
            stop_reason=stop_reason,
            elapsed_s=time.perf_counter() - began,
        )
