"""What the temporal smoothing does under frame-to-frame noise (part of `hairbot eval-segmenter`).

Each held-out image becomes a still stream of `frames` frames at 30 Hz, each with its own sensor
noise: colour noise (Gaussian, `colour_sigma` of 255), an exposure change (gain within
+-`gain_jitter`) and depth dropout (`depth_dropout` of the pixels lose their depth, as the Kinect's
dark-hair dropout does from frame to frame). The same frames are segmented one by one (smoothing
off) and as a stream (smoothing on, the service's path). Per stream: IoU against the truth over
the frames after the first `settle` (the filter starts from the first frame), and flicker, the
share of pixels whose mask value changes from one frame to the next (what a viewer sees jump).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from training.metrics import mask_score

FRAME_NS = 33_333_333


@dataclass(frozen=True)
class StreamNoise:
    colour_sigma: float = 8.0
    gain_jitter: float = 0.08
    depth_dropout: float = 0.05


def noisy_frame(rgb: np.ndarray, depth: np.ndarray | None, noise: StreamNoise,
                rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray | None]:
    """One frame of sensor noise on a still scene."""
    gain = 1.0 + rng.uniform(-noise.gain_jitter, noise.gain_jitter)
    colour = rgb.astype(np.float32) * gain + rng.normal(0.0, noise.colour_sigma, rgb.shape).astype(np.float32)
    out_rgb = np.clip(colour, 0, 255).astype(np.uint8)
    if depth is None:
        return out_rgb, None
    return out_rgb, np.where(rng.random(depth.shape) < noise.depth_dropout, 0, depth).astype(depth.dtype)


def flicker(masks: list[np.ndarray]) -> float:
    """Mean share of pixels whose value differs between consecutive masks; 0 for fewer than two."""
    if len(masks) < 2:
        return 0.0
    return float(np.mean([np.mean(a != b) for a, b in zip(masks, masks[1:])]))


def stream_scores(segmenter, rgb: np.ndarray, depth: np.ndarray | None, K: np.ndarray | None, truth: np.ndarray,
                  rng: np.random.Generator, frames: int = 10, settle: int = 3,
                  noise: StreamNoise = StreamNoise()) -> dict[str, dict[str, float]]:
    """{"off": {"iou", "flicker"}, "on": {...}} for one still scene under per-frame noise."""
    stream = [noisy_frame(rgb, depth, noise, rng) for _ in range(frames)]
    segmenter.reset_stream()
    masks = {
        "off": [segmenter.segment_image(c, d, K).mask for c, d in stream],
        "on": [segmenter.segment_frame(c, (i + 1) * FRAME_NS, d, K).mask for i, (c, d) in enumerate(stream)],
    }
    return {mode: {"iou": float(np.mean([mask_score(m, truth).iou for m in ms[settle:]])), "flicker": flicker(ms[settle:])}
            for mode, ms in masks.items()}


def smoothing_effect(segmenter, samples, frames: int, seed: int = 0) -> dict:
    """Mean `stream_scores` over `samples`: (rgb, depth, K, truth) tuples."""
    rng = np.random.default_rng(seed)
    runs = [stream_scores(segmenter, rgb, depth, K, truth, rng, frames) for rgb, depth, K, truth in samples]
    return {"streams": len(runs), "frames": frames, **{
        mode: {key: float(np.mean([r[mode][key] for r in runs])) for key in ("iou", "flicker")} for mode in ("off", "on")}}
