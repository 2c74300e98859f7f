"""Widening the decoder keeps the trained network's output and gives the new channels room to learn."""

import pytest
import torch

from services.segmenter.model import HairSegNet, ModelConfig
from training.decoder_widening import can_widen, widened_state


def _trained(decoder_channels=(16, 8, 8, 4), full_res_channels=0) -> HairSegNet:
    torch.manual_seed(1)
    net = HairSegNet(ModelConfig(input_width=64, input_height=48, decoder_channels=decoder_channels,
                                 full_res_channels=full_res_channels))
    # Trained-looking BatchNorm statistics, so that copying them (or not) shows in the output.
    for module in net.modules():
        if isinstance(module, torch.nn.BatchNorm2d):
            module.running_mean.uniform_(-0.5, 0.5)
            module.running_var.uniform_(0.5, 2.0)
            module.weight.data.uniform_(0.5, 1.5)
            module.bias.data.uniform_(-0.2, 0.2)
    # A non-zero full-resolution head, so that the step's own input columns matter.
    if full_res_channels:
        torch.nn.init.normal_(net.head1.weight, std=0.3)
    return net.eval()


@pytest.mark.parametrize("full_res_channels", [0, 4])
def test_the_wider_network_computes_what_the_trained_one_did(full_res_channels: int) -> None:
    trained = _trained(full_res_channels=full_res_channels)
    torch.manual_seed(2)
    wider = HairSegNet(ModelConfig(input_width=64, input_height=48, decoder_channels=(24, 16, 12, 8),
                                   full_res_channels=full_res_channels))
    wider.load_state_dict(widened_state(trained, wider))
    wider.eval()
    image = torch.rand(2, 3, 48, 64)
    with torch.no_grad():
        expected, got = trained(image), wider(image)
    assert torch.allclose(got, expected, atol=1e-5)
    # The new channels are live (random, not zero): they carry activations from the first step ...
    assert wider.up2.fuse.weight[4:].abs().sum() > 0
    # ... but feed the trained outputs nothing until training moves those zeros.
    assert torch.count_nonzero(wider.head.weight[:, 4:]) == 0
    assert torch.count_nonzero(wider.up2.fuse.weight[:4, 4:8]) == 0  # the up half's new columns
    assert torch.count_nonzero(wider.up2.fuse.weight[:4, 12:]) == 0  # the skip half's new columns
    assert torch.equal(wider.up2.fuse.weight[:4, 8:12], trained.up2.fuse.weight[:, 4:8])


def test_the_new_channels_get_a_gradient_into_the_output() -> None:
    trained = _trained()
    wider = HairSegNet(ModelConfig(input_width=64, input_height=48, decoder_channels=(24, 16, 12, 8)))
    wider.load_state_dict(widened_state(trained, wider))
    wider.train()
    loss = wider(torch.rand(2, 3, 48, 64)).mean()
    loss.backward()
    # The zero weights from new channels into the output get a gradient: they are not stuck.
    assert wider.head.weight.grad[:, 4:].abs().sum() > 0


def test_widening_only_adds_channels() -> None:
    assert can_widen((16, 8, 8, 4), (16, 8, 8, 4)) and can_widen((16, 8, 8, 4), (32, 8, 9, 4))
    assert not can_widen((16, 8, 8, 4), (32, 8, 4, 8))
    narrower = HairSegNet(ModelConfig(input_width=64, input_height=48, decoder_channels=(16, 8, 4, 4)))
    with pytest.raises(ValueError, match="only adds channels"):
        widened_state(_trained(), narrower)
