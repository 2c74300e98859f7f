"""The simulated world: one person (head, hair, clothes), the room, and a virtual Kinect v1.

Built from (style, seed, head params, randomisation level) and fully deterministic from them:
the same arguments and the same (view, t) give the same frame. Strands live in the head frame
(`strands`); `strands_base(t)` gives them in the base frame where the head is at time t.
"""

from __future__ import annotations

import numpy as np

from .appearance import Appearance
from .camera import VIEW_AZIMUTH_RAD, Camera, view_camera
from .combing import StrokeResult, comb
from .contact import Contact, ContactModel
from .hair_layer import HairLayer
from .head import Head, HeadParams
from .live_frame import HeadMotion, HeadShift, LiveView, image_motion
from .neatness import neatness
from .raymarch import trace_head
from .sim_frame import SimFrame
from .strands import HAIR_RGB, grow_strands
from .style import HairStyle
from .view_render import HeadLayer, ViewLayers, render_head, render_view

# Chance that a hair pixel gives no Kinect depth in a frame: dark hair returns little infrared.
HAIR_DROPOUT = {"black": 0.35, "brown": 0.15, "auburn": 0.1, "blond": 0.03, "grey": 0.05, "blue-black": 0.35}
_STREAM = {"hair": 1, "appearance": 2, "motion": 3, "camera": 4, "noise": 5, "anchors": 6}


def _view_id(view: str) -> int:
    """A stable small number per view name, for seeding."""
    if view not in VIEW_AZIMUTH_RAD:
        raise ValueError(f"unknown view {view!r}; allowed: {', '.join(VIEW_AZIMUTH_RAD)}")
    return list(VIEW_AZIMUTH_RAD).index(view)


class World:
    """Head, hair and camera; renders frames, takes comb strokes, reports neatness and contact."""

    def __init__(
        self,
        style: HairStyle,
        seed: int = 0,
        head: HeadParams | None = None,
        randomize: str = "mild",
        motion: float = 1.0,
        view_jitter: bool = False,
        cameras_around: np.ndarray | None = None,
        shift: HeadShift | None = None,
    ) -> None:
        """motion: scale of the person's sway (0 = still); view_jitter: move each view's camera
        by a seeded random offset (for datasets); cameras_around: the pose (4x4, base frame) the
        views' cameras are placed around, as a mounted Kinect is (default: the head's own rest pose,
        so the cameras follow a person placed elsewhere); shift: the person shifts in the seat at
        some time, on top of the sway."""
        self.style, self.seed, self.randomize, self.view_jitter = style, seed, randomize, view_jitter
        self.head = Head(head or HeadParams())
        self.T_base_head_rest = self.head.T_base_head
        self.T_base_views = self.T_base_head_rest if cameras_around is None else np.asarray(cameras_around, dtype=np.float64)
        self.strands = grow_strands(self.head, style, self._rng("hair"))
        self.appearance = Appearance.sample(self._rng("appearance"), randomize)
        self.motion = HeadMotion.sample(self._rng("motion"), motion)
        self.shift = shift
        self._heads: dict[str, HeadLayer] = {}
        self._live: dict[str, LiveView] = {}
        self._height: np.ndarray | None = None
        self._contact: ContactModel | None = None
        self._layer: HairLayer | None = None

    def _rng(self, stream: str, *more: int) -> np.random.Generator:
        return np.random.default_rng([self.seed, _STREAM[stream], *more])

    def head_pose(self, t: float = 0.0) -> np.ndarray:
        """T_base_head (4x4) at time t (s)."""
        return self.T_base_head_rest @ self.head_delta(t)

    def head_delta(self, t: float = 0.0) -> np.ndarray:
        """The head's motion from rest at time t (4x4, head frame): sway, then any shift."""
        delta = self.motion.delta(t)
        if self.shift is not None:
            delta = delta.copy()
            delta[:3, 3] += self.T_base_head_rest[:3, :3].T @ self.shift.at(t)
        return delta

    def strands_base(self, t: float = 0.0) -> np.ndarray:
        """(S, P, 3) strand vertices in the base frame at time t."""
        T = self.head_pose(t)
        return self.strands.points @ T[:3, :3].T + T[:3, 3]

    def camera(self, view: str) -> Camera:
        """The Kinect for a named view (camera.py), jittered per seed if view_jitter."""
        if not self.view_jitter:
            return view_camera(view, self.T_base_views)
        rng = self._rng("camera", _view_id(view))
        return view_camera(
            view,
            self.T_base_views,
            distance_m=float(rng.uniform(0.65, 1.05)),
            elevation_m=float(rng.uniform(-0.02, 0.25)),
            azimuth_jitter_rad=float(rng.normal(0, 0.2)),
        )

    def heights(self) -> np.ndarray:
        """(S, P) height of every strand vertex above the head surface, m (cached until a stroke)."""
        if self._height is None:
            self._height = self.head.sdf(self.strands.points.reshape(-1, 3)).reshape(self.strands.points.shape[:2])
        return self._height

    def hair_layer(self) -> HairLayer:
        """The hair layer over the head now (cached until a stroke)."""
        if self._layer is None:
            self._layer = HairLayer(self.strands.points, self.heights())
        return self._layer

    def layers(self, view: str) -> ViewLayers:
        """The still layers of a view (rendered once, again only after a stroke)."""
        if view not in self._live:
            if view not in self._heads:
                cam = self.camera(view)
                hits = trace_head(self.head, cam, self.T_base_head_rest)
                self._heads[view] = render_head(
                    self.head, hits, np.asarray(HAIR_RGB[self.style.color]), cam, self.appearance, self.T_base_head_rest
                )
            layers = render_view(
                self._heads[view],
                self.strands,
                self.heights(),
                self.hair_layer(),
                self.appearance,
                self.T_base_head_rest,
                self.head.params.scale,
                HAIR_DROPOUT[self.style.color],
            )
            self._live[view] = LiveView(layers, self.appearance, self._rng("anchors", _view_id(view)))
        return self._live[view].layers

    def render(self, view: str = "left", t: float = 0.0) -> SimFrame:
        """The Kinect frame of `view` at time t (s): fresh sensor noise, the head where it is at t."""
        live, A, plane, rng = self._moment(view, t)
        return live.frame(A, plane, t, view, self.head_pose(t), rng)

    def sense(self, view: str = "left", t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """`render(view, t)`'s colour (uint8) and depth (uint16 mm) alone, the same to the bit,
        without computing its ground truth: the simulated camera's frames."""
        live, A, plane, rng = self._moment(view, t)
        return live.sense(A, plane, rng)

    def _moment(self, view: str, t: float) -> tuple[LiveView, np.ndarray, np.ndarray, np.random.Generator]:
        """The view's live layers, their image motion at t, and the frame's noise generator."""
        layers = self.layers(view)
        live = self._live[view]
        A, plane = image_motion(layers, live.anchors, self.T_base_head_rest, self.head_delta(t))
        return live, A, plane, self._rng("noise", _view_id(view), int(round(t * 1e6)) % (1 << 63))

    def apply_stroke(self, poses: np.ndarray, times_s: np.ndarray, width_m: float, depth_m: float) -> StrokeResult:
        """Comb the hair: poses (N, 4, 4) comb poses in the base frame at times_s (N,); width_m the
        comb's width; depth_m the length of its teeth (combing.py says what the comb catches).
        The head may sway: each pose is taken relative to the head where it is at that time."""
        poses, times_s = np.asarray(poses, float), np.asarray(times_s, float)
        if poses.ndim != 3 or poses.shape[1:] != (4, 4) or len(times_s) != len(poses):
            raise ValueError("poses must be (N, 4, 4) with one time per pose")
        local = np.array([np.linalg.inv(self.head_pose(t)) @ T for T, t in zip(poses, times_s, strict=True)])
        result = comb(self.head, self.strands, local, width_m, depth_m)
        if result.strands_moved:
            self._live.clear()
            self._height, self._layer, self._contact = None, None, None
        return result

    def neatness(self) -> dict[str, float]:
        """Neatness of the hair now (neatness.py)."""
        return neatness(self.head, self.style, self.strands)

    def contact_force(self, T_base_comb: np.ndarray, t: float = 0.0, width_m: float = 0.06) -> Contact:
        """Force on a comb at T_base_comb (4x4, base frame) with the head where it is at time t."""
        if self._contact is None:
            self._contact = ContactModel(self.head, self.hair_layer())
        return self._contact.force(T_base_comb, self.head_pose(t), width_m)
