"""Training on synthetic blobs: the loss falls, checkpoints are written, resume is exact."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
import torch

from services.segmenter.model import HairSegNet, ModelConfig, load_weights
from training.datasets import TEST, TRAIN, FileDataset, sim_folder
from training.segmenter_training import (
    EpochReport,
    NetworkSamples,
    TrainConfig,
    checkpoint_config,
    guided_loss,
    segmentation_loss,
    train,
)

CONFIG = TrainConfig(input_width=64, input_height=48, epochs=3, batch_size=8, learning_rate=3e-3, dice_weight=0.5)
CPU = torch.device("cpu")


@pytest.fixture(scope="module")
def blobs(write_sim, tmp_path_factory: pytest.TempPathFactory) -> FileDataset:
    return sim_folder(write_sim(tmp_path_factory.mktemp("sim"), n_train=24, n_test=8))


@pytest.fixture(scope="module")
def full_run(blobs: FileDataset, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[EpochReport]]:
    out = tmp_path_factory.mktemp("run")
    return out, train(blobs.split(TRAIN), blobs.split(TEST), CONFIG, out, device=CPU, progress_stream=None)


def test_loss_falls_and_held_out_scores_are_reported(full_run: tuple[Path, list[EpochReport]]) -> None:
    _, history = full_run
    assert [r.epoch for r in history] == [1, 2, 3]
    assert history[-1].train_loss < 0.85 * history[0].train_loss
    assert max(r.val_iou for r in history) > 0.5
    assert all(0.0 <= r.val_iou <= r.val_f1 <= 1.0 for r in history)  # F1 >= IoU for any mask pair
    assert set(history[-1].val_by_style) == {"straight", "curly"}


def test_checkpoints_are_written(full_run: tuple[Path, list[EpochReport]]) -> None:
    out, history = full_run
    model = load_weights(out / "best.pt", CPU)
    assert (model.config.input_width, model.config.input_height) == (64, 48)
    assert len(json.loads((out / "history.json").read_text())) == 3
    assert checkpoint_config(out / "last.pt") == CONFIG


def test_the_best_epoch_is_the_one_whose_pipeline_scores_best(full_run: tuple[Path, list[EpochReport]],
                                                               blobs: FileDataset) -> None:
    # best.pt is chosen by the held-out IoU through the segmenter (box, network, guided
    # upsampling), and scoring the saved file so gives that epoch's figure again.
    from services.segmenter.segment import Segmenter
    from training.evaluation import pipeline_iou

    out, history = full_run
    assert all(0.0 <= r.pipeline_iou <= 1.0 for r in history)
    best = max(history, key=lambda r: r.pipeline_iou)
    saved = Segmenter.from_weights(out / "best.pt", device=CPU)
    assert pipeline_iou(saved, blobs.split(TEST)) == pytest.approx(best.pipeline_iou, abs=1e-6)
    assert json.loads((out / "history.json").read_text())[best.epoch - 1]["pipeline_iou"] == pytest.approx(best.pipeline_iou)


def test_best_pt_follows_the_pipelines_score_not_the_networks(blobs: FileDataset, tmp_path: Path,
                                                               monkeypatch: pytest.MonkeyPatch) -> None:
    import training.segmenter_training as training

    scores = iter([0.5, 0.7, 0.6])  # the pipeline's held-out IoU after epochs 1, 2, 3
    monkeypatch.setattr(training, "pipeline_iou", lambda segmenter, samples: next(scores))
    best_after: dict[int, bytes] = {}

    def keep_best(line: str) -> None:
        best_after[int(line.split("/")[0].split()[-1])] = (tmp_path / "best.pt").read_bytes()

    history = train(blobs.split(TRAIN), blobs.split(TEST), CONFIG, tmp_path, device=CPU, log=keep_best, progress_stream=None)
    assert [r.pipeline_iou for r in history] == [0.5, 0.7, 0.6]
    assert best_after[1] != best_after[2] == best_after[3] == (tmp_path / "best.pt").read_bytes()


def test_interrupted_then_resumed_run_matches_the_uninterrupted_one(
    blobs: FileDataset, full_run: tuple[Path, list[EpochReport]], tmp_path: Path
) -> None:
    def stop_after_epoch_2(line: str) -> None:
        if line.startswith("epoch 2/"):
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        train(blobs.split(TRAIN), blobs.split(TEST), CONFIG, tmp_path, device=CPU, log=stop_after_epoch_2,
              progress_stream=None)
    resumed = train(blobs.split(TRAIN), blobs.split(TEST), CONFIG, tmp_path, resume=tmp_path / "last.pt",
                    device=CPU, progress_stream=None)
    _, reference = full_run
    assert [r.epoch for r in resumed] == [1, 2, 3]
    assert [r.train_loss for r in resumed] == pytest.approx([r.train_loss for r in reference], rel=1e-5)
    assert resumed[-1].val_iou == pytest.approx(reference[-1].val_iou, abs=1e-6)
    assert [r.pipeline_iou for r in resumed] == pytest.approx([r.pipeline_iou for r in reference], abs=1e-6)


def test_resume_refuses_another_configuration(full_run: tuple[Path, list[EpochReport]], blobs: FileDataset,
                                              tmp_path: Path) -> None:
    out, _ = full_run
    other = TrainConfig(input_width=96, input_height=72, epochs=3)
    with pytest.raises(ValueError, match="was trained with"):
        train(blobs.split(TRAIN), blobs.split(TEST), other, tmp_path, resume=out / "last.pt", device=CPU)


def test_fine_tuning_starts_from_the_trained_weights(full_run: tuple[Path, list[EpochReport]], blobs: FileDataset,
                                                     tmp_path: Path) -> None:
    out, history = full_run
    one_epoch = TrainConfig(**{**CONFIG.__dict__, "epochs": 1, "learning_rate": 1e-4})
    tuned = train(blobs.split(TRAIN), blobs.split(TEST), one_epoch, tmp_path / "tuned", init_weights=out / "best.pt",
                  device=CPU, progress_stream=None)
    fresh = train(blobs.split(TRAIN), blobs.split(TEST), one_epoch, tmp_path / "fresh", device=CPU,
                  progress_stream=None)
    assert tuned[0].train_loss < 0.8 * fresh[0].train_loss, "the first epoch already starts trained"
    assert tuned[0].train_loss < 1.2 * history[-1].train_loss
    # A learned full-resolution step can be added to weights without it (it starts at zero) ...
    stepped = TrainConfig(**{**one_epoch.__dict__, "full_res_channels": 4})
    added = train(blobs.split(TRAIN), blobs.split(TEST), stepped, tmp_path / "added", init_weights=out / "best.pt",
                  device=CPU, progress_stream=None)
    assert added[0].train_loss < 0.8 * fresh[0].train_loss
    # ... but not taken away.
    with pytest.raises(ValueError, match="--full-res-channels 4"):
        train(blobs.split(TRAIN), blobs.split(TEST), one_epoch, tmp_path / "removed",
              init_weights=tmp_path / "added" / "best.pt", device=CPU, progress_stream=None)
    # Another input size fine-tunes the same weights (the network is fully convolutional) ...
    larger = TrainConfig(**{**one_epoch.__dict__, "input_width": 96, "input_height": 72})
    resized = train(blobs.split(TRAIN), blobs.split(TEST), larger, tmp_path / "larger", init_weights=out / "best.pt",
                    device=CPU, progress_stream=None)
    assert resized[0].train_loss < 0.8 * fresh[0].train_loss
    # ... a wider decoder grows from theirs and starts where they were (decoder_widening.py) ...
    from training.segmenter_training import _load_trained_weights

    trained_net = load_weights(out / "best.pt", CPU)
    trained = trained_net.state_dict()
    wider = HairSegNet(ModelConfig(input_width=64, input_height=48, decoder_channels=(160, 80, 40, 20)))
    _load_trained_weights(wider, out / "best.pt")
    image = torch.rand(1, 3, 48, 64)
    with torch.no_grad():
        assert torch.allclose(wider.eval()(image), trained_net(image), atol=1e-5)
    # ... and a narrower one takes only their encoder: its own decoder starts from scratch.
    torch.manual_seed(0)
    narrower = HairSegNet(ModelConfig(input_width=64, input_height=48, decoder_channels=(64, 32, 16, 8)))
    untouched = {k: v.clone() for k, v in narrower.state_dict().items()}
    _load_trained_weights(narrower, out / "best.pt")
    for key, value in narrower.state_dict().items():
        expected = trained[key] if key.startswith("encoder.") else untouched[key]
        assert torch.equal(value, expected), key
    widened = train(blobs.split(TRAIN), blobs.split(TEST), TrainConfig(**{**one_epoch.__dict__, "decoder_channels": [160, 80, 40, 20]}),
                    tmp_path / "wider", init_weights=out / "best.pt", device=CPU, progress_stream=None)
    assert load_weights(tmp_path / "wider" / "best.pt", CPU).config.decoder_channels == (160, 80, 40, 20)
    assert checkpoint_config(tmp_path / "wider" / "last.pt").decoder_channels == (160, 80, 40, 20)
    assert widened[0].train_loss < 0.8 * fresh[0].train_loss, "the wider network starts trained too"


def test_bce_and_dice_terms_by_hand() -> None:
    logits = torch.zeros(1, 1, 2, 2)  # probability 0.5 everywhere
    target = torch.tensor([[[[1.0, 1.0], [0.0, 0.0]]]])
    assert segmentation_loss(logits, target, 0.0).item() == pytest.approx(math.log(2))
    dice = (2 * 0.5 * 2 + 1) / (0.5 * 4 + 2 + 1)  # (2 p.t + 1) / (sum p + sum t + 1)
    assert segmentation_loss(logits, target, 0.5).item() == pytest.approx(math.log(2) + 0.5 * (1 - dice))
    confident = torch.where(target > 0, 20.0, -20.0)
    assert segmentation_loss(confident, target, 1.0).item() < 1e-6


def test_the_guided_loss_scores_the_probability_after_the_guided_upsampling(blobs: FileDataset, tmp_path: Path) -> None:
    import cv2
    import numpy as np

    from training.augmentation import AugmentationConfig

    samples = NetworkSamples(blobs.split(TRAIN), (64, 48), AugmentationConfig(), seed=0, roi_margin=0.25, detail=2)
    image, mask, fine_image, fine_mask = samples[0]
    assert image.shape == (3, 48, 64) and fine_image.shape == (3, 96, 128) and fine_mask.shape == (1, 96, 128)
    area = cv2.resize(fine_image.permute(1, 2, 0).numpy(), (64, 48), interpolation=cv2.INTER_AREA)
    np.testing.assert_allclose(image.permute(1, 2, 0).numpy(), area, atol=1 / 255 + 1e-6)  # as the segmenter shrinks
    # The truth itself, as the network's logits, scores near zero; the wrong mask does not.
    truth_logits = torch.where(mask[None] > 0.5, 12.0, -12.0)
    right = guided_loss(truth_logits, image[None], fine_image[None], fine_mask[None]).item()
    wrong = guided_loss(-truth_logits, image[None], fine_image[None], fine_mask[None]).item()
    assert right < 0.05 < 0.2 < wrong
    guided = TrainConfig(**{**CONFIG.__dict__, "epochs": 1, "guided_weight": 2.0})
    history = train(blobs.split(TRAIN), blobs.split(TEST), guided, tmp_path / "guided", device=CPU, progress_stream=None)
    assert math.isfinite(history[0].train_loss) and checkpoint_config(tmp_path / "guided" / "last.pt").guided_weight == 2.0


def test_realism_varies_the_training_samples_and_trains(blobs: FileDataset, tmp_path: Path) -> None:
    from training.augmentation import AugmentationConfig
    from training.realism import RealismConfig

    every_time = RealismConfig(negative=0.5, greyscale=1.0, jpeg=1.0)
    plain = NetworkSamples(blobs.split(TRAIN), (64, 48), AugmentationConfig(), seed=0, roi_margin=0.25)
    varied = NetworkSamples(blobs.split(TRAIN), (64, 48), AugmentationConfig(), seed=0, roi_margin=0.25, realism=every_time)
    pairs = [(plain[i], varied[i]) for i in range(len(plain))]
    assert all(torch.allclose(v[0][0], v[0][1]) and torch.allclose(v[0][1], v[0][2]) for _, v in pairs), "greyscale"
    assert any(not v[1].any() and p[1].any() for p, v in pairs), "some samples became negatives, without hair"
    config = TrainConfig(**{**CONFIG.__dict__, "epochs": 1, "realism": 0.5})
    history = train(blobs.split(TRAIN), blobs.split(TEST), config, tmp_path / "real", device=CPU, progress_stream=None)
    assert math.isfinite(history[0].train_loss) and checkpoint_config(tmp_path / "real" / "last.pt").realism == 0.5
    assert RealismConfig().scaled(0.5).background == RealismConfig().background / 2


def test_empty_held_out_split_is_refused(blobs: FileDataset, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="held-out"):
        train(blobs.split(TRAIN), blobs.split("nothing"), CONFIG, tmp_path, device=CPU)
