"""The network: shapes at any input size, a small weights file, save/load, inference preparation."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from services.segmenter.model import (
    HairSegNet, ModelConfig, WeightsNotFoundError, load_weights, prepare_for_inference, save_weights,
)

MAX_WEIGHTS_BYTES = 10 * 1024 * 1024  # the limit for the shipped weights


@pytest.mark.parametrize("size", [(64, 48), (224, 168), (161, 117)])
def test_one_logit_channel_at_the_input_size(size: tuple[int, int]) -> None:
    width, height = size
    out = HairSegNet(ModelConfig(input_width=width, input_height=height))(torch.rand(2, 3, height, width))
    assert out.shape == (2, 1, height, width)


def test_weights_file_is_small_and_round_trips(tmp_path: Path) -> None:
    torch.manual_seed(0)
    model = HairSegNet(ModelConfig(input_width=96, input_height=72)).eval()
    save_weights(model, tmp_path / "w.pt")
    assert (tmp_path / "w.pt").stat().st_size <= MAX_WEIGHTS_BYTES
    loaded = load_weights(tmp_path / "w.pt", torch.device("cpu"))
    assert (loaded.config.input_width, loaded.config.input_height) == (96, 72)
    x = torch.rand(1, 3, 72, 96)
    with torch.no_grad():
        assert torch.equal(model(x), loaded(x))


def test_missing_weights_say_how_to_get_them(tmp_path: Path) -> None:
    with pytest.raises(WeightsNotFoundError, match="hairbot train-segmenter"):
        load_weights(tmp_path / "none.pt")


def test_foreign_file_is_refused(tmp_path: Path) -> None:
    torch.save({"something": torch.zeros(1)}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match="not a hairbot segmenter weights file"):
        load_weights(tmp_path / "other.pt")


def test_prepared_network_computes_what_the_model_does() -> None:
    torch.manual_seed(0)
    model = HairSegNet(ModelConfig(input_width=128, input_height=96)).eval()
    # Non-trivial BatchNorm statistics: the prepared network must use them (eval mode), not the
    # batch's own statistics as a network left in training mode would.
    for module in model.modules():
        if isinstance(module, torch.nn.BatchNorm2d):
            module.running_mean.uniform_(-0.5, 0.5)
            module.running_var.uniform_(0.5, 2.0)
    x = torch.rand(1, 3, 96, 128)
    with torch.no_grad():
        expected = model(x)
    prepared = prepare_for_inference(model, (128, 96), torch.device("cpu"))
    with torch.inference_mode():
        actual = prepared(x.contiguous(memory_format=torch.channels_last))
    assert torch.allclose(actual, expected, atol=1e-4)


def test_decoder_uses_the_skips() -> None:
    # A change confined to one 1/2-resolution patch of the image must change the output there more
    # than a 1/16 bottleneck alone could localise it: the gradient of the output at a pixel with
    # respect to the input must peak near that pixel.
    torch.manual_seed(0)
    model = HairSegNet(ModelConfig(input_width=128, input_height=96)).eval()
    x = torch.rand(1, 3, 96, 128, requires_grad=True)
    model(x)[0, 0, 30, 40].backward()
    saliency = x.grad.abs().sum(1)[0]
    row, col = divmod(int(saliency.argmax()), 128)
    assert abs(row - 30) <= 4 and abs(col - 40) <= 4
