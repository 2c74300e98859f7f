"""The hair segmentation network: SqueezeNet 1.1 encoder, deconvolution decoder with skips.

As in the paper, the encoder is SqueezeNet and the decoder mirrors it with transposed
convolutions (ConvTranspose2d); skip connections from the encoder's 1/8, 1/4 and 1/2 outputs
bring back the boundary detail lost at 1/16. The output is one logit channel at the input's
resolution (sigmoid gives the hair probability). Optionally (`full_res_channels` > 0) a last
learned step to the input's own resolution, fused with the image itself, adds a correction to the
bilinearly upsampled logits: at 1/2 the output grid is 2-4 frame pixels wide, and most of the
remaining error lies within 2 pixels of the hair's outline.

Input: float32 RGB in [0, 1], (N, 3, H, W); ImageNet normalisation happens inside the model so
every caller feeds the same thing. The network's input size is a setting saved with the weights
(`input_width` x `input_height`); the caller resizes the frame, or with `roi_margin` > 0 a box
around the hair (hair_roi.py), to it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

from services.segmenter.squeezenet import OUT_CHANNELS, SKIP_CHANNELS, SqueezeNetEncoder

WEIGHTS_FORMAT = "hairbot-segmenter-weights/1"
CHECKPOINT_FORMAT = "hairbot-segmenter-checkpoint/1"
# Where the shipped default weights live (package data, written by `hairbot train-segmenter`).
DEFAULT_WEIGHTS_PATH = Path(__file__).resolve().parent / "weights" / "hair_segmenter.pt"

WARMUP_CALLS = 2
# The network's default input (width, height): 3.3x below the Kinect's 640x480. Hair is a large
# region; at this size the network took 13-17 ms (p50) on one core of the shared 2-core machine
# (`hairbot bench segmenter`), leaving room for the refinement within a 30 Hz frame.
DEFAULT_INPUT_SIZE = (192, 144)
IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


@dataclass(frozen=True, kw_only=True)
class ModelConfig:
    """Settings saved with the weights. Input size in pixels (width, height) of the network.
    roi_margin: 0, the network sees whole frames; > 0, it was trained on boxes around the hair
    with about this margin (hair_roi.py), and the segmenter crops the frame likewise."""

    input_width: int = DEFAULT_INPUT_SIZE[0]
    input_height: int = DEFAULT_INPUT_SIZE[1]
    decoder_channels: tuple[int, int, int, int] = (128, 64, 32, 16)  # at 1/16, 1/8, 1/4, 1/2
    roi_margin: float = 0.0
    full_res_channels: int = 0  # 0: the last step 1/2 -> 1 is bilinear only

    def __post_init__(self) -> None:
        if self.input_width < 32 or self.input_height < 32:
            raise ValueError(f"input size {self.input_width}x{self.input_height} is below 32x32")
        if self.roi_margin < 0.0:
            raise ValueError(f"roi_margin must be >= 0, got {self.roi_margin}")
        if self.full_res_channels < 0:
            raise ValueError(f"full_res_channels must be >= 0, got {self.full_res_channels}")
        object.__setattr__(self, "decoder_channels", tuple(self.decoder_channels))


class UpBlock(nn.Module):
    """Transposed conv x2, then fuse with a 1x1-projected encoder skip by a 3x3 conv."""

    def __init__(self, in_ch: int, skip_ch: int, out_ch: int) -> None:
        super().__init__()
        self.up = nn.ConvTranspose2d(in_ch, out_ch, kernel_size=4, stride=2, padding=1, bias=False)
        self.up_norm = nn.BatchNorm2d(out_ch)
        # Projecting the skip keeps the fuse conv small (the skips carry 64-256 channels).
        self.skip = nn.Conv2d(skip_ch, out_ch, kernel_size=1, bias=False)
        self.fuse = nn.Conv2d(2 * out_ch, out_ch, kernel_size=3, padding=1, bias=False)
        self.fuse_norm = nn.BatchNorm2d(out_ch)

    def forward(self, x: torch.Tensor, skip: torch.Tensor) -> torch.Tensor:
        # SqueezeNet's unpadded conv and ceil-mode pools give odd sizes: output_size picks the
        # transposed conv's output padding so the result lines up with the skip (2n or 2n + 1).
        x = self.up(x, output_size=skip.shape[-2:])
        x = F.relu(self.up_norm(x), inplace=True)
        x = torch.cat([x, self.skip(skip)], 1)
        return F.relu(self.fuse_norm(self.fuse(x)), inplace=True)


class FullResStep(nn.Module):
    """The 1/2 features, projected and brought bilinearly to the input's size (SqueezeNet's
    unpadded first conv makes 1/2 not exactly half), fused with the image by two 3x3 convs."""

    def __init__(self, in_ch: int, out_ch: int) -> None:
        super().__init__()
        self.project = nn.Conv2d(in_ch, out_ch, kernel_size=1, bias=False)
        self.fuse = nn.Sequential(
            nn.Conv2d(out_ch + 3, out_ch, kernel_size=3, padding=1, bias=False), nn.BatchNorm2d(out_ch),
            nn.ReLU(inplace=True),
            nn.Conv2d(out_ch, out_ch, kernel_size=3, padding=1, bias=False), nn.BatchNorm2d(out_ch),
            nn.ReLU(inplace=True),
        )

    def forward(self, x: torch.Tensor, image: torch.Tensor) -> torch.Tensor:
        x = F.interpolate(self.project(x), size=image.shape[-2:], mode="bilinear", align_corners=False)
        return self.fuse(torch.cat([x, image], 1))


class HairSegNet(nn.Module):
    """(N, 3, H, W) RGB in [0, 1] -> (N, 1, H, W) hair logits."""

    def __init__(self, config: ModelConfig = ModelConfig()) -> None:
        super().__init__()
        self.config = config
        c16, c8, c4, c2 = config.decoder_channels
        self.encoder = SqueezeNetEncoder()
        self.reduce = nn.Sequential(
            nn.Conv2d(OUT_CHANNELS, c16, kernel_size=1, bias=False), nn.BatchNorm2d(c16), nn.ReLU(inplace=True)
        )
        skip2, skip4, skip8 = SKIP_CHANNELS
        self.up8 = UpBlock(c16, skip8, c8)
        self.up4 = UpBlock(c8, skip4, c4)
        self.up2 = UpBlock(c4, skip2, c2)
        self.head = nn.Conv2d(c2, 1, kernel_size=1)
        self.up1 = self.head1 = None
        if config.full_res_channels:
            self.up1 = FullResStep(c2, config.full_res_channels)
            self.head1 = nn.Conv2d(config.full_res_channels, 1, kernel_size=1)
            # Zero at first: a network fine-tuned from one without this step starts where it was.
            nn.init.zeros_(self.head1.weight)
            nn.init.zeros_(self.head1.bias)
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)

    def forward(self, rgb: torch.Tensor) -> torch.Tensor:
        normalised = (rgb - self.mean) / self.std
        (skip2, skip4, skip8), x = self.encoder(normalised)
        x = self.up8(self.reduce(x), skip8)
        x = self.up4(x, skip4)
        x = self.up2(x, skip2)
        logits = F.interpolate(self.head(x), size=rgb.shape[-2:], mode="bilinear", align_corners=False)
        if self.up1 is None:
            return logits
        return logits + self.head1(self.up1(x, normalised))


def default_device() -> torch.device:
    """CUDA when present, otherwise CPU."""
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


class WeightsNotFoundError(FileNotFoundError):
    """No segmenter weights at the given path; the message says how to get them."""


def weights_payload(model: HairSegNet, outline: nn.Module | None = None) -> dict:
    """What a weights file holds: format tag, model config and the state_dict; with `outline`
    (an outline_refiner.OutlineRefiner trained on this network's output) its shape and state too."""
    payload = {"format": WEIGHTS_FORMAT, "config": asdict(model.config), "state_dict": model.state_dict()}
    if outline is not None:
        payload["outline"] = {"channels": outline.channels, "dilations": list(outline.dilations),
                              "state_dict": outline.state_dict()}
    return payload


def save_weights(model: HairSegNet, path: Path, outline: nn.Module | None = None) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save(weights_payload(model, outline), path)


def read_weights(path: Path) -> dict:
    """The payload of a weights file (or of a training checkpoint's weights), checked."""
    if not path.is_file():
        raise WeightsNotFoundError(
            f"no segmenter weights at {path}. Train them with `hairbot train-segmenter --sim-dir DIR "
            "--out RUN_DIR` (or --figaro DIR / --celebamask DIR) and pass `--weights RUN_DIR/best.pt`"
        )
    payload = torch.load(path, map_location="cpu", weights_only=True)
    if isinstance(payload, dict) and payload.get("format") == CHECKPOINT_FORMAT:
        payload = payload["weights"]
    if not isinstance(payload, dict) or payload.get("format") != WEIGHTS_FORMAT:
        raise ValueError(f"{path} is not a hairbot segmenter weights file ({WEIGHTS_FORMAT})")
    return payload


def load_weights(path: Path, device: torch.device | None = None) -> HairSegNet:
    """Build the network from a weights file (or a training checkpoint) in eval mode on `device`."""
    return network_from(read_weights(path), device)


def network_from(payload: dict, device: torch.device | None = None) -> HairSegNet:
    """The network of a `read_weights` payload, in eval mode on `device`."""
    model = HairSegNet(ModelConfig(**payload["config"]))
    model.load_state_dict(payload["state_dict"], strict=True)
    return model.to(device or default_device()).eval()


def prepare_for_inference(model: nn.Module, input_size: tuple[int, int], device: torch.device) -> nn.Module:
    """`model` in eval mode on `device`, channels-last (oneDNN's preferred layout on CPU), warmed
    up at `input_size` (width, height) so that the first real frame is not the slow one.

    In a one-off test on 2 cores, TorchScript freezing (deprecated in torch 2.13) and torch.compile
    (a 54 s compile) were each ~20% faster; neither is worth it here.
    """
    model = model.to(device).eval().to(memory_format=torch.channels_last)
    width, height = input_size
    example = torch.zeros(1, 3, height, width, device=device).contiguous(memory_format=torch.channels_last)
    with torch.inference_mode():
        for _ in range(WARMUP_CALLS):
            model(example)
    return model
