"""Function-preserving widening of the decoder (Net2WiderNet's idea, by zero fan-out).

A trained network's decoder is grown to more channels at each scale so that the wider network
computes exactly what the trained one did: every trained weight is copied into the top-left block
of the larger tensor, and the weights from the new channels into the trained outputs are zero. The
new channels keep their fresh random weights (and BatchNorm's neutral start), so they learn from
the first step while the output does not move. Grown 1.5x from the shipped network it reached
val 0.946 in 30 epochs (as the same-size network fine-tuned alike did), where a 1.5x decoder from
scratch had stayed at 0.941 (model card): the trained decoder is not thrown away.
"""

from __future__ import annotations

import re

import torch

from services.segmenter.model import HairSegNet

# UpBlock.fuse reads cat([up, skip]): its input columns are two halves, each of the block's width.
_CONCAT_INPUT = re.compile(r"^up\d+\.fuse\.weight$")
# ConvTranspose2d keeps its weights as (in, out, kh, kw); every other layer here as (out, in, ...).
_TRANSPOSED = re.compile(r"^up\d+\.up\.weight$")


def can_widen(narrow: tuple[int, ...], wide: tuple[int, ...]) -> bool:
    """True when every scale of `wide` has at least the channels of `narrow`."""
    return len(narrow) == len(wide) and all(n <= w for n, w in zip(narrow, wide))


def widened_state(trained: HairSegNet, wider: HairSegNet) -> dict[str, torch.Tensor]:
    """`trained`'s state dict grown to `wider`'s shapes (the encoder is the same in both). Only
    `trained`'s keys: a full-resolution step that `wider` adds is the caller's. Raises ValueError
    where `wider` is narrower anywhere."""
    narrow, wide = trained.config.decoder_channels, wider.config.decoder_channels
    if not can_widen(narrow, wide):
        raise ValueError(f"a decoder of {wide} channels cannot hold one of {narrow}: widening only adds channels")
    fresh = wider.state_dict()
    return {key: _grow(key, old, fresh[key]) if old.shape != fresh[key].shape else old.clone()
            for key, old in trained.state_dict().items()}


def _grow(key: str, old: torch.Tensor, fresh: torch.Tensor) -> torch.Tensor:
    grown = fresh.clone()
    if grown.dim() <= 1:  # biases, BatchNorm's scale, shift and running statistics
        grown[: old.shape[0]] = old
        return grown
    if _TRANSPOSED.match(key):
        return _grow_matrix(old.transpose(0, 1), grown.transpose(0, 1), concat=False).transpose(0, 1).contiguous()
    return _grow_matrix(old, grown, concat=bool(_CONCAT_INPUT.match(key)))


def _grow_matrix(old: torch.Tensor, grown: torch.Tensor, *, concat: bool) -> torch.Tensor:
    """`old` (out, in, ...) into `grown`'s first rows; those rows read nothing from new inputs."""
    rows, cols = old.shape[:2]
    if concat:
        half_old, half_new = cols // 2, grown.shape[1] // 2
        columns = [*range(half_old), *range(half_new, half_new + half_old)]
    else:
        columns = list(range(cols))
    grown[:rows] = 0.0
    grown[:rows, columns] = old
    return grown
