"""The accept gate: only a Decision naming exactly a held, ok, fresh, intact preview opens it."""

from __future__ import annotations

from dataclasses import replace

import pytest

from common.messages import Decision, trajectory_hash
from services.arm_jaco.preview_gate import PreviewGate, Refused

from .conftest import slow_move


@pytest.fixture(scope="module")
def preview():
    return slow_move()


def renamed(p, trajectory_id: str):
    """The same preview under another id, hashed again (as its maker would)."""
    return replace(p, trajectory_id=trajectory_id, content_hash=trajectory_hash(trajectory_id, p.dt, p.q, p.comb_poses))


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
    previews = [renamed(preview, f"t{i}") for i in range(4)]
    for i, p in enumerate(previews):
        gate.offer(p, float(i))
    with pytest.raises(Refused, match="no preview"):
        gate.open(accept(previews[0]), 4.0)
    assert all(gate.open(accept(p), 4.0) is p for p in previews[1:])


def test_age_counts_from_the_preview_own_stamp(preview):
    """The attack of issue 25: a preview stamped an hour ago, sent now, ran (the age counted from
    arrival). Now it is an hour old on arrival; a stamp from the future is refused too."""
    gate = PreviewGate(max_age_s=60)
    now_ns = preview.stamp_ns
    old = renamed(preview, "old")
    gate.offer(old, 100.0, wall_ns=now_ns + 3600 * 10**9)
    with pytest.raises(Refused, match="3600 s old"):
        gate.open(accept(old), 100.0)
    future = renamed(preview, "future")
    gate.offer(future, 100.0, wall_ns=now_ns - 120 * 10**9)
    with pytest.raises(Refused, match="in the future"):
        gate.open(accept(future), 100.0)
    skewed = renamed(preview, "skewed")  # a few seconds of clock skew either way is fine
    gate.offer(skewed, 100.0, wall_ns=now_ns - 5 * 10**9)
    assert gate.open(accept(skewed), 100.0) is skewed


def test_a_preview_sent_again_under_a_new_id_fails_its_hash(preview):
    """The forged preview of issue 25 recomputed the hash; the id is in it, so renaming a real
    preview without re-hashing fails, and a hash names one id."""
    gate = PreviewGate(max_age_s=60)
    renamed = replace(preview, trajectory_id="renamed")
    gate.offer(renamed, 0.0, wall_ns=preview.stamp_ns)
    with pytest.raises(Refused, match="does not match its own hash"):
        gate.open(accept(renamed), 1.0)
