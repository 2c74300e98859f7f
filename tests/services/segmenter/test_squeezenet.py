"""The encoder must be torchvision's SqueezeNet 1.1, name for name, so its ImageNet file loads."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import torch

from services.segmenter.squeezenet import ImageNetWeightsError, SqueezeNetEncoder, load_imagenet_weights

# torchvision's squeezenet1_1 `features`, written out from the architecture (Iandola et al.,
# v1.1): index -> (in, squeeze, expand1x1, expand3x3).
FIRE_SPECS = {3: (64, 16, 64, 64), 4: (128, 16, 64, 64), 6: (128, 32, 128, 128), 7: (256, 32, 128, 128),
              9: (256, 48, 192, 192), 10: (384, 48, 192, 192), 11: (384, 64, 256, 256), 12: (512, 64, 256, 256)}


def torchvision_shapes() -> dict[str, tuple[int, ...]]:
    shapes = {"features.0.weight": (64, 3, 3, 3), "features.0.bias": (64,)}
    for i, (cin, sq, e1, e3) in FIRE_SPECS.items():
        shapes |= {
            f"features.{i}.squeeze.weight": (sq, cin, 1, 1), f"features.{i}.squeeze.bias": (sq,),
            f"features.{i}.expand1x1.weight": (e1, sq, 1, 1), f"features.{i}.expand1x1.bias": (e1,),
            f"features.{i}.expand3x3.weight": (e3, sq, 3, 3), f"features.{i}.expand3x3.bias": (e3,),
        }
    return shapes


def fake_torchvision_file(path: Path, shapes: dict[str, tuple[int, ...]]) -> dict[str, torch.Tensor]:
    generator = torch.Generator().manual_seed(1)
    state = {k: torch.randn(s, generator=generator) for k, s in shapes.items()}
    state |= {"classifier.1.weight": torch.randn(1000, 512, 1, 1), "classifier.1.bias": torch.randn(1000)}
    torch.save(state, path)
    return state


def test_parameter_names_and_shapes_are_torchvisions() -> None:
    actual = {k: tuple(v.shape) for k, v in SqueezeNetEncoder().state_dict().items()}
    assert actual == torchvision_shapes()


def test_imagenet_file_loads_into_the_encoder(tmp_path: Path) -> None:
    state = fake_torchvision_file(tmp_path / "squeezenet1_1.pth", torchvision_shapes())
    encoder = SqueezeNetEncoder()
    load_imagenet_weights(encoder, tmp_path / "squeezenet1_1.pth")
    for key, value in encoder.state_dict().items():
        assert torch.equal(value, state[key]), key


def test_squeezenet_1_0_file_is_refused_with_the_offending_key(tmp_path: Path) -> None:
    shapes = torchvision_shapes() | {"features.0.weight": (96, 3, 7, 7), "features.0.bias": (96,)}
    fake_torchvision_file(tmp_path / "v10.pth", shapes)
    with pytest.raises(ImageNetWeightsError, match=r"features\.0\.weight"):
        load_imagenet_weights(SqueezeNetEncoder(), tmp_path / "v10.pth")


def test_missing_and_unexpected_keys_are_named(tmp_path: Path) -> None:
    shapes = torchvision_shapes()
    del shapes["features.12.expand3x3.bias"]
    shapes["extra.weight"] = (3,)
    fake_torchvision_file(tmp_path / "odd.pth", shapes)
    with pytest.raises(ImageNetWeightsError, match=r"features\.12\.expand3x3\.bias.*extra\.weight"):
        load_imagenet_weights(SqueezeNetEncoder(), tmp_path / "odd.pth")


def test_missing_file_says_nothing_is_downloaded(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="nothing is downloaded"):
        load_imagenet_weights(SqueezeNetEncoder(), tmp_path / "absent.pth")


def test_skip_sizes_follow_torchvision_strides() -> None:
    def conv(n: int) -> int:  # 3x3, stride 2, no padding
        return (n - 3) // 2 + 1

    def pool(n: int) -> int:  # 3x3, stride 2, ceil mode
        return math.ceil((n - 3) / 2) + 1

    height, width = 168, 224
    expected_h = [conv(height), pool(conv(height)), pool(pool(conv(height))), pool(pool(pool(conv(height))))]
    expected_w = [conv(width), pool(conv(width)), pool(pool(conv(width))), pool(pool(pool(conv(width))))]
    skips, out = SqueezeNetEncoder()(torch.rand(1, 3, height, width))
    sizes = [tuple(t.shape[-2:]) for t in [*skips, out]]
    assert sizes == list(zip(expected_h, expected_w))
    assert [t.shape[1] for t in [*skips, out]] == [64, 128, 256, 512]
