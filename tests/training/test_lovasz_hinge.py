"""The Lovász hinge on arrays: its weights are the Jaccard loss's steps, at margin-1 logits it is
twice 1 - IoU, and descending it raises the IoU of a free prediction."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from training.lovasz_hinge import jaccard_steps, lovasz_hinge
from training.metrics import mask_score
from training.segmenter_training import TrainConfig, segmentation_loss


def _jaccard_loss(truth: np.ndarray, wrong: np.ndarray) -> float:
    """1 - IoU when exactly the pixels `wrong` are mispredicted."""
    predicted = truth.astype(bool) ^ wrong
    union = (predicted | truth.astype(bool)).sum()
    return 1.0 - (predicted & truth.astype(bool)).sum() / union if union else 0.0


def test_jaccard_steps_are_the_jaccard_loss_of_each_longer_prefix_wrong() -> None:
    rng = np.random.default_rng(3)
    truth = (rng.random(40) < 0.4).astype(np.float32)
    steps = jaccard_steps(torch.from_numpy(truth)).numpy()
    for k in range(1, len(truth) + 1):
        wrong = np.arange(len(truth)) < k
        assert steps[:k].sum() == pytest.approx(_jaccard_loss(truth, wrong), abs=1e-6)
    assert steps.sum() == pytest.approx(1.0)


def test_at_margin_one_logits_the_hinge_is_twice_one_minus_iou() -> None:
    rng = np.random.default_rng(5)
    truth = rng.random((2, 1, 12, 16)) < 0.3
    predicted = truth ^ (rng.random(truth.shape) < 0.15)
    logits = torch.from_numpy(np.where(predicted, 1.0, -1.0).astype(np.float32))  # errors 0 or 2
    loss = lovasz_hinge(logits, torch.from_numpy(truth.astype(np.float32))).item()
    ious = [mask_score(p[0], t[0]).iou for p, t in zip(predicted, truth, strict=True)]
    assert loss == pytest.approx(2.0 * (1.0 - np.mean(ious)), rel=1e-5)


def test_a_right_prediction_with_margin_costs_nothing() -> None:
    truth = torch.zeros(1, 1, 8, 8)
    truth[..., 2:6, 2:6] = 1.0
    assert lovasz_hinge(torch.where(truth > 0, 3.0, -3.0), truth).item() == 0.0


def test_descending_the_hinge_raises_the_iou() -> None:
    rng = np.random.default_rng(7)
    truth = torch.from_numpy((rng.random((1, 1, 16, 16)) < 0.35).astype(np.float32))
    logits = torch.from_numpy(rng.normal(0, 1, (1, 1, 16, 16)).astype(np.float32)).requires_grad_(True)
    before = mask_score(logits.detach().numpy()[0, 0] > 0, truth.numpy()[0, 0] > 0.5).iou
    optimizer = torch.optim.SGD([logits], lr=50.0)  # a pixel's weight is ~1/256 here
    for _ in range(30):
        optimizer.zero_grad()
        lovasz_hinge(logits, truth).backward()
        optimizer.step()
    after = mask_score(logits.detach().numpy()[0, 0] > 0, truth.numpy()[0, 0] > 0.5).iou
    assert before < 0.6 and after > 0.95


def test_the_training_loss_adds_the_hinge_with_its_weight() -> None:
    truth = torch.tensor([[[[1.0, 0.0], [1.0, 0.0]]]])
    logits = torch.tensor([[[[1.0, 1.0], [-1.0, -1.0]]]])  # one hit, one miss, one false alarm
    plain = segmentation_loss(logits, truth, 0.0)
    assert segmentation_loss(logits, truth, 0.0, 0.5).item() == pytest.approx(plain.item() + 0.5 * 2.0 * (1 - 1 / 3))
    with pytest.raises(ValueError, match="loss weights"):
        TrainConfig(lovasz_weight=-1.0)
