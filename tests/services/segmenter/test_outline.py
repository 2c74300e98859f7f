"""Outline refiner: starts as the guided upsampling, saved with the network, learns the outline."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from services.segmenter.model import HairSegNet, ModelConfig, read_weights, save_weights
from services.segmenter.outline_refiner import OutlineRefiner, outline_from, refine_outline
from services.segmenter.segment import Segmenter
from training.datasets import TEST, TRAIN, sim_folder
from training.outline_training import OutlineTrainConfig, train_outline

CPU = torch.device("cpu")


def _network() -> HairSegNet:
    torch.manual_seed(0)
    return HairSegNet(ModelConfig(input_width=64, input_height=48)).eval()


def test_an_untrained_refiner_changes_nothing():
    rng = np.random.default_rng(0)
    colour = rng.integers(0, 255, (3, 24, 24, 3), dtype=np.uint8)
    guided, bilinear = rng.uniform(0.01, 0.99, (2, 3, 24, 24)).astype(np.float32)
    refined = refine_outline(OutlineRefiner(), colour, guided, bilinear, CPU)  # the 16x16 centres
    np.testing.assert_allclose(refined, guided[:, 4:-4, 4:-4], atol=1e-5)
    with pytest.raises(ValueError):
        OutlineRefiner(0)
    with pytest.raises(ValueError):
        OutlineRefiner(8, (1, 0, 1))


def test_the_refiner_travels_in_the_weights_file_and_the_segmenter_uses_it(tmp_path: Path):
    refiner = OutlineRefiner(4, (1, 3, 1, 2)).eval()
    torch.nn.init.normal_(refiner.body[-1].weight)  # no longer the identity
    save_weights(_network(), tmp_path / "with.pt", refiner)
    save_weights(_network(), tmp_path / "without.pt")
    assert outline_from(read_weights(tmp_path / "without.pt"), CPU) is None
    loaded = outline_from(read_weights(tmp_path / "with.pt"), CPU)
    assert (loaded.channels, loaded.dilations, loaded.halo) == (4, (1, 3, 1, 2), 7)
    x = (torch.rand(1, 3, 20, 24), torch.rand(1, 1, 20, 24), torch.rand(1, 1, 20, 24))
    with torch.no_grad():
        assert torch.allclose(loaded(*x), refiner(*x), atol=1e-5)  # channels-last: same sums, other order
    rgb = np.random.default_rng(1).integers(0, 255, (72, 96, 3), dtype=np.uint8)
    on, off = Segmenter.from_weights(tmp_path / "with.pt", device=CPU, outline=True), Segmenter.from_weights(tmp_path / "with.pt", device=CPU)
    assert on.outline is not None and off.outline is None
    assert not np.allclose(on.frame_probability(rgb)[0], off.frame_probability(rgb)[0])
    assert Segmenter.from_weights(tmp_path / "with.pt", device=CPU, upsampling=None, outline=True).outline is None
    with pytest.raises(ValueError, match="guided"):
        Segmenter(_network(), input_size=(64, 48), device=CPU, upsampling=None, outline=refiner)


def test_training_learns_the_outline_of_blobs(write_sim, tmp_path: Path):
    # An untrained network's probability says little; the refiner, seeing the colour at full
    # resolution, learns where the reddish blob ends.
    blobs = sim_folder(write_sim(tmp_path / "sim", n_train=16, n_test=6, size=(128, 96)))
    save_weights(_network(), tmp_path / "net.pt")
    config = OutlineTrainConfig(steps=120, batch_size=16, patch_px=32, learning_rate=1e-2, channels=4, eval_every=60)
    history = train_outline(tmp_path / "net.pt", blobs.split(TRAIN), blobs.split(TEST), config, tmp_path / "out.pt",
                            log=lambda _: None, progress_stream=None)
    assert [h[0] for h in history] == [0, 60, 120]
    assert max(h[2] for h in history[1:]) > history[0][2] + 0.2
    assert Segmenter.from_weights(tmp_path / "out.pt", device=CPU, outline=True).outline is not None
    with pytest.raises(ValueError, match="held-out"):
        train_outline(tmp_path / "net.pt", blobs.split(TRAIN), blobs.split("nothing"), config, tmp_path / "x.pt")
