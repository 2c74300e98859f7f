"""SqueezeNet 1.1 feature extractor (Iandola et al. 2016), laid out exactly as torchvision's.

The parameter names and shapes match torchvision's `squeezenet1_1().features`, so the ImageNet
state_dict a user downloads (`squeezenet1_1-b8a52dc0.pth`, ~4.8 MB) loads into this encoder without
torchvision being installed. Nothing is downloaded here: the user points to the file.

Strides (no padding on the first conv, ceil-mode pooling, as torchvision): for an input of H x W
the skip outputs have sizes (H-3)//2+1 (1/2), then ceil-mode halvings (1/4, 1/8, 1/16).
"""

from __future__ import annotations

from pathlib import Path

import torch
from torch import nn


class Fire(nn.Module):
    """Squeeze (1x1) then expand (1x1 and 3x3, concatenated): the SqueezeNet building block."""

    def __init__(self, in_ch: int, squeeze_ch: int, expand1x1_ch: int, expand3x3_ch: int) -> None:
        super().__init__()
        # Attribute names are torchvision's: they become the state_dict keys.
        self.squeeze = nn.Conv2d(in_ch, squeeze_ch, kernel_size=1)
        self.squeeze_activation = nn.ReLU(inplace=True)
        self.expand1x1 = nn.Conv2d(squeeze_ch, expand1x1_ch, kernel_size=1)
        self.expand1x1_activation = nn.ReLU(inplace=True)
        self.expand3x3 = nn.Conv2d(squeeze_ch, expand3x3_ch, kernel_size=3, padding=1)
        self.expand3x3_activation = nn.ReLU(inplace=True)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.squeeze_activation(self.squeeze(x))
        return torch.cat(
            [self.expand1x1_activation(self.expand1x1(x)), self.expand3x3_activation(self.expand3x3(x))], 1
        )


# Indices into `features` whose outputs feed the decoder's skip connections, and their channels.
SKIP_INDICES: tuple[int, ...] = (1, 4, 7)  # after conv1+ReLU (1/2), fire3 (1/4), fire5 (1/8)
SKIP_CHANNELS: tuple[int, ...] = (64, 128, 256)
OUT_CHANNELS = 512  # after fire9, at 1/16


class SqueezeNetEncoder(nn.Module):
    """SqueezeNet 1.1 `features`; returns the skip tensors (1/2, 1/4, 1/8) and the 1/16 output."""

    def __init__(self) -> None:
        super().__init__()
        self.features = nn.Sequential(
            nn.Conv2d(3, 64, kernel_size=3, stride=2),
            nn.ReLU(inplace=True),
            nn.MaxPool2d(kernel_size=3, stride=2, ceil_mode=True),
            Fire(64, 16, 64, 64),
            Fire(128, 16, 64, 64),
            nn.MaxPool2d(kernel_size=3, stride=2, ceil_mode=True),
            Fire(128, 32, 128, 128),
            Fire(256, 32, 128, 128),
            nn.MaxPool2d(kernel_size=3, stride=2, ceil_mode=True),
            Fire(256, 48, 192, 192),
            Fire(384, 48, 192, 192),
            Fire(384, 64, 256, 256),
            Fire(512, 64, 256, 256),
        )
        for module in self.modules():
            if isinstance(module, nn.Conv2d):
                nn.init.kaiming_uniform_(module.weight)
                nn.init.zeros_(module.bias)

    def forward(self, x: torch.Tensor) -> tuple[list[torch.Tensor], torch.Tensor]:
        skips: list[torch.Tensor] = []
        for index, layer in enumerate(self.features):
            x = layer(x)
            if index in SKIP_INDICES:
                skips.append(x)
        return skips, x


class ImageNetWeightsError(ValueError):
    """The given file is not a torchvision SqueezeNet 1.1 state_dict."""


def load_imagenet_weights(encoder: SqueezeNetEncoder, path: Path) -> None:
    """Copy torchvision's SqueezeNet 1.1 ImageNet weights (a state_dict file) into `encoder`.

    Every `features.*` tensor must be present with the right shape; the classifier
    (`classifier.*`, the 1000-class head) is not used and is ignored. Anything else is an error.
    """
    if not path.is_file():
        raise FileNotFoundError(
            f"no ImageNet weights at {path}: download torchvision's squeezenet1_1-b8a52dc0.pth "
            "yourself (nothing is downloaded at run time) or train without --imagenet-weights"
        )
    loaded = torch.load(path, map_location="cpu", weights_only=True)
    if not isinstance(loaded, dict):
        raise ImageNetWeightsError(f"{path} holds a {type(loaded).__name__}, not a state_dict")
    expected = encoder.state_dict()
    features = {k: v for k, v in loaded.items() if k.startswith("features.")}
    unexpected = sorted(k for k in loaded if not k.startswith(("features.", "classifier.")))
    missing = sorted(k for k in expected if k not in features)
    unexpected += sorted(k for k in features if k not in expected)
    mismatched = [
        f"{k}: file {tuple(v.shape)} vs SqueezeNet 1.1 {tuple(expected[k].shape)}"
        for k, v in features.items()
        if k in expected and v.shape != expected[k].shape
    ]
    if missing or unexpected or mismatched:
        problems = [f"missing {missing}"] * bool(missing) + [f"unexpected {unexpected}"] * bool(unexpected)
        raise ImageNetWeightsError(
            f"{path} is not torchvision's SqueezeNet 1.1 state_dict (is it 1.0?): "
            + "; ".join(problems + mismatched)
        )
    encoder.load_state_dict(features, strict=True)
