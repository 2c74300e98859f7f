"""The segmenter: network at its small input size, probability back at full resolution, then
the paper's refinement and the hair plane.

Per frame: the colour image, or with weights trained on boxes around the hair (`roi_margin` > 0)
the box around the previous frame's hair or, failing that, around a first coarse pass over the
whole frame (hair_roi.py), resized to the network's input; hair probability, guided upsampling
into the frame (guided_upsampling.py; bilinear with `upsampling=None`) and, when asked and the
weights carry one, the learned outline refinement (outline_refiner.py), temporal smoothing
(stream mode only), spatial refinement at full resolution (refinement.py) and, with depth and
intrinsics, the hair plane (hair_plane.py). One image without depth (a photograph) with a frontal
face in it has the middle of its faces taken out of the hair (face_detection.py) and its hair
grown around the face along the image's colours (photo_refinement.py).

Images: colour uint8 RGB (H, W, 3); depth uint16 (H, W) registered to the colour image, 0 = no
depth, `depth_scale` metres per unit (Kinect: 0.001); K 3x3 intrinsics in pixels.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import torch
from torch import nn

from common.hair_plane import HairPlane, fit_hair_plane, hair_points
from services.segmenter.face_detection import detect_faces
from services.segmenter.guided_upsampling import GuidedUpsampling, guided_upsample
from services.segmenter.hair_roi import BOX_MARGIN, RoiBox, box_around, crop_to_input, paste_probability
from services.segmenter.model import DEFAULT_WEIGHTS_PATH, default_device, network_from, prepare_for_inference, read_weights
from services.segmenter.outline_band import BandSettings, Windows
from services.segmenter.outline_refiner import OutlineRefiner, outline_from, refine_outline
from services.segmenter.photo_refinement import refine_photo
from services.segmenter.refinement import RefinementConfig, refine_mask
from services.segmenter.temporal_smoothing import ExponentialMaskSmoother, SmoothingConfig


@dataclass(frozen=True)
class SegmentTiming:
    """Milliseconds: network (resize, inference), refine (smoothing, upsampling, refinement), plane."""

    network_ms: float
    refine_ms: float
    plane_ms: float


@dataclass(frozen=True)
class SegmentationResult:
    """mask: bool (H, W), refined. probability: float32 (H, W) in [0, 1], the network's (smoothed
    in stream mode) before refinement. plane: camera frame, None without depth and K or hair.
    smoothing_reset: the temporal filter restarted at this frame (always True for one image).
    roi: the box of the frame the network looked at."""

    mask: np.ndarray
    probability: np.ndarray
    plane: HairPlane | None
    smoothing_reset: bool
    timing: SegmentTiming
    roi: RoiBox


class Segmenter:
    """Holds the prepared network and, for a stream, the temporal filter's state."""

    def __init__(
        self,
        model: nn.Module,
        *,
        input_size: tuple[int, int],
        device: torch.device | None = None,
        refinement: RefinementConfig = RefinementConfig(),
        smoothing: SmoothingConfig = SmoothingConfig(),
        upsampling: GuidedUpsampling | None = GuidedUpsampling(),
        outline: OutlineRefiner | None = None,
        band: BandSettings = BandSettings(),
        box_margin: float = BOX_MARGIN,
    ) -> None:
        """model: (1, 3, h, w) RGB in [0, 1] -> (1, 1, h, w) logits. input_size: (w, h) pixels.
        The model's `config.roi_margin` (0 when it has none) says whether it looks at hair boxes;
        if so, `box_margin` x the hair's size is the margin of the box it sees (for weights
        trained with another --roi-margin M, about 0.6 M).
        upsampling: how the probability comes to full resolution (None: bilinear). outline: the
        learned outline refinement after the guided upsampling (outline_refiner.py; needs it). band:
        where both run (outline_band.py)."""
        if box_margin < 0.0:
            raise ValueError(f"box_margin must be >= 0, got {box_margin}")
        if outline is not None and upsampling is None:
            raise ValueError("the outline refiner corrects the guided upsampling: use upsampling='guided'")
        self.input_size = input_size
        self.device = device or default_device()
        self.refinement = refinement
        self.upsampling = upsampling
        self.outline = outline
        self.band = band
        config = getattr(model, "config", None)
        self.box_margin = box_margin if getattr(config, "roi_margin", 0.0) > 0.0 else None  # None: whole frames
        self._network = prepare_for_inference(model, input_size, self.device)
        self._smoother = ExponentialMaskSmoother(smoothing)
        self._last_mask: np.ndarray | None = None  # stream mode: where the next box comes from

    @classmethod
    def from_weights(
        cls,
        path: Path = DEFAULT_WEIGHTS_PATH,
        *,
        device: torch.device | None = None,
        input_size: tuple[int, int] | None = None,
        refinement: RefinementConfig = RefinementConfig(),
        smoothing: SmoothingConfig = SmoothingConfig(),
        upsampling: GuidedUpsampling | None = GuidedUpsampling(),
        outline: bool = False,
        box_margin: float = BOX_MARGIN,
    ) -> Segmenter:
        """Load a weights file; the input size defaults to the one it was trained at. outline: use
        the file's outline refiner if it has one (and the upsampling is guided). Off by default: on
        2 CPU cores it takes the live frame rate below 30 frames/s (weights/MODEL_CARD.md)."""
        device = device or default_device()
        payload = read_weights(path)
        model = network_from(payload, device)
        size = input_size or (model.config.input_width, model.config.input_height)
        refiner = outline_from(payload, device) if outline and upsampling is not None else None
        return cls(model, input_size=size, device=device, refinement=refinement, smoothing=smoothing,
                   upsampling=upsampling, outline=refiner, box_margin=box_margin)

    def reset_stream(self) -> None:
        """Forget the stream: the next `segment_frame` starts the temporal filter (and the box) afresh."""
        self._smoother.reset()
        self._last_mask = None

    def network_probability(self, rgb: np.ndarray) -> np.ndarray:
        """Hair probability, float32 (h, w) at the network's input size, of the whole image."""
        return self._infer(cv2.resize(rgb, self.input_size, interpolation=cv2.INTER_AREA))

    def network_view(self, rgb: np.ndarray, prior: np.ndarray | None = None) -> tuple[RoiBox, np.ndarray, np.ndarray]:
        """What the network looked at and saw: the box of the frame (the whole frame, or with
        box-trained weights the box around `prior`, a bool mask of where the hair was, or else around a
        coarse pass; the whole frame when neither finds hair), that box resized to the input
        (h, w, 3) uint8, and its hair probability float32 (h, w)."""
        whole = RoiBox.whole(rgb.shape)
        box = None
        if self.box_margin is not None:
            if prior is not None:
                box = box_around(prior, self.input_size, self.box_margin)
            if box is None:
                coarse = (self.network_probability(rgb) > 0.5).astype(np.uint8)
                coarse = cv2.resize(coarse, (whole.width, whole.height), interpolation=cv2.INTER_NEAREST)
                box = box_around(coarse.astype(bool), self.input_size, self.box_margin)
        if box is None:
            box = whole
        seen = crop_to_input(rgb, box, self.input_size)
        return box, seen, self._infer(seen)

    def frame_probability(self, rgb: np.ndarray, prior: np.ndarray | None = None) -> tuple[np.ndarray, RoiBox]:
        """Hair probability float32 (H, W) of the frame, and the box the network looked at
        (`network_view`), brought to full resolution (`full_resolution`)."""
        box, seen, small = self.network_view(rgb, prior)
        return self.full_resolution(rgb, box, seen, small), box

    def full_resolution(self, rgb: np.ndarray, box: RoiBox, seen: np.ndarray, small: np.ndarray) -> np.ndarray:
        """A probability `small` (h, w) at the network's input of the frame's `box`, whose pixels
        the network saw as `seen` (`network_view`), in the frame (H, W) float32: bilinearly, then
        along the outline (the band of outline_band.py) by the guided upsampling and the outline
        refiner, if set."""
        probability = paste_probability(small, box, rgb.shape)
        if self.upsampling is None:
            return probability
        crop, bilinear = rgb[box.slices], probability[box.slices]  # a view: pasted into last
        windows = Windows.band(bilinear, self.band, self.outline.halo if self.outline is not None else 0)
        if len(windows):
            guided = guided_upsample(small, seen, crop, self.upsampling, windows)
            if self.outline is not None:
                guided = refine_outline(self.outline, windows.take(crop), guided, windows.take(bilinear), self.device)
            windows.paste(probability[box.slices], guided)
        return probability

    def _infer(self, small: np.ndarray) -> np.ndarray:
        tensor = torch.from_numpy(small).to(self.device).permute(2, 0, 1)[None].float().div_(255.0)
        with torch.inference_mode():
            logits = self._network(tensor.contiguous(memory_format=torch.channels_last))
            return torch.sigmoid(logits)[0, 0].cpu().numpy()

    def segment_frame(
        self,
        rgb: np.ndarray,
        stamp_ns: int,
        depth: np.ndarray | None = None,
        K: np.ndarray | None = None,
        depth_scale: float = 0.001,
    ) -> SegmentationResult:
        """One frame of a stream stamped `stamp_ns`: with temporal smoothing."""
        return self._segment(rgb, depth, K, depth_scale, stamp_ns)

    def segment_image(
        self, rgb: np.ndarray, depth: np.ndarray | None = None, K: np.ndarray | None = None, depth_scale: float = 0.001,
        faces: bool = True,
    ) -> SegmentationResult:
        """One image on its own: no temporal smoothing, the stream's state is left untouched. With
        no depth and `faces`, a photograph: the middle of every frontal face found
        (face_detection.py) is not hair, and the hair is grown around the largest face from the
        network's surest pixels (photo_refinement.py) instead of the usual refinement."""
        return self._segment(rgb, depth, K, depth_scale, None, faces and depth is None)

    def _segment(
        self, rgb: np.ndarray, depth: np.ndarray | None, K: np.ndarray | None, depth_scale: float, stamp_ns: int | None,
        faces: bool = False,
    ) -> SegmentationResult:
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise ValueError(f"colour must be uint8 (H, W, 3), got {rgb.dtype} {rgb.shape}")
        if depth is not None and depth.shape != rgb.shape[:2]:
            raise ValueError(f"depth {depth.shape} is not registered to colour {rgb.shape[:2]}")
        started = time.perf_counter()
        stream = stamp_ns is not None
        probability, box = self.frame_probability(rgb, self._last_mask if stream else None)
        found = detect_faces(rgb) if faces else []
        for face in found:
            probability[face.middle(probability.shape)] = 0.0
        network_done = time.perf_counter()
        reset = True
        if stream:
            probability = self._smoother.update(probability, stamp_ns)
            reset = self._smoother.last_update_reset
        photo = refine_photo(rgb, probability, found) if found else None
        mask = refine_mask(probability, rgb, depth, depth_scale, self.refinement) if photo is None else photo
        if stream:
            self._last_mask = mask
        refine_done = time.perf_counter()
        plane = None
        if depth is not None and K is not None:
            plane = fit_hair_plane(hair_points(mask, depth, np.asarray(K, dtype=np.float64), depth_scale))
        timing = SegmentTiming(
            network_ms=1e3 * (network_done - started),
            refine_ms=1e3 * (refine_done - network_done),
            plane_ms=1e3 * (time.perf_counter() - refine_done),
        )
        return SegmentationResult(
            mask=mask, probability=probability, plane=plane, smoothing_reset=reset, timing=timing, roi=box
        )
