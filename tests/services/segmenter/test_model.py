"""The network: shapes at any input size, a small weights file, save/load, inference preparation."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from services.segmenter.model import (
    HairSegNet,
    ModelConfig,
    WeightsNotFoundError,
    load_weights,
    prepare_for_inference,
    save_weights,
)

MAX_WEIGHTS_BYTES = 10 * 1024 * 1024  # the limit for the shipped weights


@pytest.mark.parametrize("full_res_channels", [0, 8])
@pytest.mark.parametrize("size", [(64, 48), (224, 168), (161, 117)])
def test_one_logit_channel_at_the_input_size(size: tuple[int, int], full_res_channels: int) -> None:
    width, height = size
    model = HairSegNet(ModelConfig(input_width=width, input_height=height, full_res_channels=full_res_channels))
    assert model(torch.rand(2, 3, height, width)).shape == (2, 1, height, width)


def test_full_resolution_step_sees_single_pixels() -> None:
    # Bilinear logits from 1/2 barely react to one input pixel; the learned step fed with the
    # image itself (its head made non-zero) reacts most within its 5x5 footprint around it.
    def change_from_one_pixel(full_res_channels: int) -> torch.Tensor:
        torch.manual_seed(0)
        model = HairSegNet(ModelConfig(input_width=64, input_height=48, full_res_channels=full_res_channels)).eval()
        if full_res_channels:
            torch.nn.init.normal_(model.head1.weight)
        x = torch.rand(1, 3, 48, 64)
        y = x.clone()
        y[0, :, 20, 31] = 1.0 - y[0, :, 20, 31]
        with torch.no_grad():
            return (model(y) - model(x)).abs()[0, 0]

    with_step, without = change_from_one_pixel(8), change_from_one_pixel(0)
    row, col = divmod(int(with_step.argmax()), 64)
    assert abs(row - 20) <= 2 and abs(col - 31) <= 2
    assert with_step.max() > 4 * without.max()


def test_full_resolution_step_starts_at_zero() -> None:
    # Added to trained weights it must leave their output as it was until fine-tuning moves it.
    torch.manual_seed(0)
    without = HairSegNet(ModelConfig(input_width=64, input_height=48)).eval()
    with_step = HairSegNet(ModelConfig(input_width=64, input_height=48, full_res_channels=8)).eval()
    with_step.load_state_dict({**with_step.state_dict(), **without.state_dict()})
    x = torch.rand(1, 3, 48, 64)
    with torch.no_grad():
        assert torch.equal(without(x), with_step(x))
    with pytest.raises(ValueError, match="full_res_channels"):
        ModelConfig(full_res_channels=-1)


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
