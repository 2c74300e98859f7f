"""The accept gate: only a Decision naming exactly a held, ok, fresh, intact preview opens it."""

from __future__ import annotations

from dataclasses import replace

import pytest

from common.messages import Decision
from services.arm_jaco.preview_gate import PreviewGate, Refused

from .conftest import slow_move


@pytest.fixture(scope="module")
def preview():
    return slow_move()


def accept(p, **overrides) -> Decision:
    return Decision(**{"trajectory_id": p.trajectory_id, "content_hash": p.content_hash, "accept": True, "source": "t", **overrides})


def test_the_exact_decision_opens_it_once(preview):
    gate = PreviewGate(max_age_s=10)
    gate.offer(preview, 0.0)
    assert gate.open(accept(preview), 9.0) is preview
    with pytest.raises(Refused, match="no preview"):
        gate.open(accept(preview), 9.1)  # one accept, one run: replaying the decision does nothing


@pytest.mark.parametrize("case, decision, why", [
    ("wrong hash", {"content_hash": "0" * 64}, "content hash does not match"),
    ("unknown id", {"trajectory_id": "nope"}, "no preview 'nope'"),
    ("a rejection", {"accept": False}, "rejects"),
])
def test_anything_but_the_exact_decision_is_refused(preview, case, decision, why):
    gate = PreviewGate(max_age_s=10)
    gate.offer(preview, 0.0)
    with pytest.raises(Refused, match=why):
        gate.open(accept(preview, **decision), 1.0)
    assert gate.open(accept(preview), 1.0) is preview, f"{case}: the preview is still there for the right decision"


def test_stale_not_ok_and_altered_previews_are_refused(preview):
    gate = PreviewGate(max_age_s=10)
    gate.offer(preview, 0.0)
    with pytest.raises(Refused, match="old"):
        gate.open(accept(preview), 10.5)
    refused = replace(preview, trajectory_id="bad", ok=False, reason="unreachable")
    gate.offer(refused, 0.0)
    with pytest.raises(Refused, match="not ok: unreachable"):
        gate.open(accept(refused), 1.0)
    q = preview.q.copy()
    q[5:, 0] += 0.3  # altered after hashing; the old hash still names it
    altered = replace(preview, trajectory_id="altered", q=q)
    gate.offer(altered, 0.0)
    with pytest.raises(Refused, match="does not match its own hash"):
        gate.open(accept(altered), 1.0)


def test_only_the_newest_previews_are_held(preview):
    gate = PreviewGate(max_age_s=10, capacity=3)
    previews = [replace(preview, trajectory_id=f"t{i}") for i in range(4)]
    for i, p in enumerate(previews):
        gate.offer(p, float(i))
    with pytest.raises(Refused, match="no preview"):
        gate.open(accept(previews[0]), 4.0)
    assert all(gate.open(accept(p), 4.0) is p for p in previews[1:])
