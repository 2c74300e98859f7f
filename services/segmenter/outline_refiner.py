"""Learned outline refinement: a small convolutional network at the frame's full resolution that
corrects the hair probability along the hair's outline.

The network sees the hair's box at 192x144, so one of its pixels spans 2-4 frame pixels. Guided
upsampling (guided_upsampling.py) brings its probability to full resolution along the colour
edges, but most of the error left lies on the outline: on the held-out val split, pixels within
2 px of the true outline were 5.1 % of the union of predicted and true hair, all farther ones
0.6 %. This refiner looks at the box's full-resolution colour, the guided probability and the
bilinear one, and adds a correction to the guided probability's logit. Its last layer starts at
zero, so an untrained refiner changes nothing. By default three 3x3 convolutions (the second
dilated by 2) and a 1x1, 8 channels: a 9x9 pixel view, ~1,500 multiply-adds a pixel; `dilations`
(one per 3x3 convolution) widens the view, and `halo` says how far it reaches.

Trained with the segmenter's network frozen (`hairbot train-outline`, outline_training.py) and
saved in the same weights file (model.py), since it learns that network's errors.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from services.segmenter.model import IMAGENET_MEAN, IMAGENET_STD

_EPS = 1e-4  # probabilities are clipped to [eps, 1 - eps] before their logit
DEFAULT_DILATIONS = (1, 2, 1)  # of the 3x3 convolutions: a 9x9 view


class OutlineRefiner(nn.Module):
    """(rgb (N, 3, H, W) in [0, 1], guided (N, 1, H, W), bilinear (N, 1, H, W)) -> hair logits."""

    def __init__(self, channels: int = 8, dilations: tuple[int, ...] = DEFAULT_DILATIONS) -> None:
        """channels: of each 3x3 convolution; dilations: one per 3x3 convolution, in order."""
        super().__init__()
        dilations = tuple(int(d) for d in dilations)
        if channels < 1 or not dilations or min(dilations) < 1:
            raise ValueError(f"the outline refiner needs >= 1 channel and dilations >= 1, got {channels}, {dilations}")
        self.channels, self.dilations = channels, dilations
        layers: list[nn.Module] = []
        for i, d in enumerate(dilations):
            layers += [nn.Conv2d(5 if i == 0 else channels, channels, 3, padding=d, dilation=d), nn.ReLU(inplace=True)]
        self.body = nn.Sequential(*layers, nn.Conv2d(channels, 1, 1))
        nn.init.zeros_(self.body[-1].weight)
        nn.init.zeros_(self.body[-1].bias)
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)

    @property
    def halo(self) -> int:
        """How far a refined pixel sees, in pixels each way."""
        return sum(self.dilations)

    def forward(self, rgb: torch.Tensor, guided: torch.Tensor, bilinear: torch.Tensor, *, valid: bool = False) -> torch.Tensor:
        """valid: no zero padding, so the logits are `halo` smaller on every side, each from real
        pixels only (the segmenter's windows; in its 24 px ones 42 % fewer multiply-adds than
        padding and dropping the same rim). Padded, the default, for training's patches."""
        x = torch.cat([(rgb - self.mean) / self.std, guided, bilinear], 1)
        if valid:
            for layer in self.body:
                x = F.conv2d(x, layer.weight, layer.bias, dilation=layer.dilation) if isinstance(layer, nn.Conv2d) else layer(x)
            h = self.halo
            guided = guided[..., h : guided.shape[-2] - h, h : guided.shape[-1] - h]
        else:
            x = self.body(x)
        g = guided.clamp(_EPS, 1.0 - _EPS)
        return torch.log(g / (1.0 - g)) + x


def refiner_inputs(colour: np.ndarray, guided: np.ndarray, bilinear: np.ndarray) -> tuple[torch.Tensor, ...]:
    """The refiner's inputs for N windows of a box (outline_band.py; the whole box is one): their
    colour uint8 (N, S, S, 3), guided probability (N, S, S) and the network's own probability
    brought up bilinearly (N, S, S), as (N, C, S, S) tensors."""
    rgb = torch.from_numpy(np.ascontiguousarray(colour)).permute(0, 3, 1, 2).float().div_(255.0)
    return rgb, torch.from_numpy(guided.astype(np.float32))[:, None], torch.from_numpy(bilinear.astype(np.float32))[:, None]


def refine_outline(refiner: OutlineRefiner, colour: np.ndarray, guided: np.ndarray, bilinear: np.ndarray,
                   device: torch.device) -> np.ndarray:
    """The refined probability of N windows (see `refiner_inputs`) at their centres: (N, S - 2 halo,
    S - 2 halo) float32, from the windows' own pixels alone (no zero padding)."""
    # Channels-last: oneDNN's few-channel convolutions at full resolution ran 2.6x faster so.
    inputs = [t.to(device).contiguous(memory_format=torch.channels_last) for t in refiner_inputs(colour, guided, bilinear)]
    with torch.inference_mode():
        return torch.sigmoid(refiner(*inputs, valid=True))[:, 0].cpu().numpy()


def outline_from(payload: dict, device: torch.device) -> OutlineRefiner | None:
    """The outline refiner of a `model.read_weights` payload, or None if it has none."""
    saved = payload.get("outline")
    if saved is None:
        return None
    refiner = OutlineRefiner(int(saved["channels"]), tuple(saved.get("dilations", DEFAULT_DILATIONS)))
    refiner.load_state_dict(saved["state_dict"], strict=True)
    return refiner.to(device).eval().to(memory_format=torch.channels_last)
