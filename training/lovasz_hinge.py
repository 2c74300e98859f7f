"""The Lovász hinge (Berman, Triki and Blaschko, CVPR 2018): a convex surrogate of 1 - IoU that
a network can descend directly, per image.

The held-out score is the IoU of each image averaged over images, so a small head of hair weighs
as much as a large one; BCE weighs pixels, and most of the error left lies in the few pixels along
the outline. The hinge sorts an image's pixel errors (1 - logit x sign, sign +1 on hair, -1 off)
from worst to best and weighs each by how much the Jaccard loss grows when that pixel and all
worse ones are counted wrong: the Lovász extension of the Jaccard loss, exact at 0/1 errors.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F


def jaccard_steps(truth_sorted: torch.Tensor) -> torch.Tensor:
    """The Lovász extension's weights for pixels sorted by error, worst first: entry i is the
    Jaccard loss with the first i + 1 pixels wrong minus that with the first i wrong. Truth (P,)
    float 0/1 in the same order. They sum to 1, the Jaccard loss with every pixel wrong; the union
    is never 0, since the first pixel is either hair or wrongly predicted hair."""
    hair = truth_sorted.sum()
    intersection = hair - truth_sorted.cumsum(0)
    union = hair + (1.0 - truth_sorted).cumsum(0)
    jaccard = 1.0 - intersection / union
    return torch.cat([jaccard[:1], jaccard[1:] - jaccard[:-1]])


def lovasz_hinge(logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Mean over the batch of each image's Lovász hinge. logits and target (N, 1, H, W), target
    0/1 (hair = 1)."""
    losses = []
    for image_logits, image_truth in zip(logits.flatten(1), target.flatten(1), strict=True):
        signs = 2.0 * image_truth - 1.0
        errors = 1.0 - image_logits * signs
        errors_sorted, order = torch.sort(errors, descending=True)
        # The weights depend only on the order, not on the logits: no gradient through them.
        losses.append(torch.dot(F.relu(errors_sorted), jaccard_steps(image_truth[order]).detach()))
    return torch.stack(losses).mean()
