"""The trajectory service's side of the can-start region: each probe is planned as the click's
path would be, its answer agrees with the preview, and the sweep waits while the arm moves."""

from __future__ import annotations

import numpy as np

from common.messages import REGION_OK, REGION_REFUSED, REGION_UNKNOWN, PathCandidate, PathProbes, PathRegion

from .test_preview_desk import candidates, desk_for, scene  # noqa: F401  (scene: a fixture)


def _probes(scene, count: int = 8) -> tuple[PathProbes, list[PathCandidate]]:  # noqa: F811
    paths = list(candidates(scene))[::2][:count]  # one direction: a start per cell
    points = np.concatenate([c.points for c in paths])
    probes = PathProbes(frame_stamp_ns=10, frame_seq=3, probe_id="q1", cell_px=20,
                        starts=np.array([c.points[0] for c in paths], np.float32),
                        lengths=np.array([len(c.points) for c in paths], np.int32), points=points.astype(np.float32))
    return PathProbes.decode(probes.encode()), paths


def test_each_probe_gets_what_its_preview_would_say(scene):  # noqa: F811
    probes, paths = _probes(scene)
    desk = desk_for(scene)
    assert desk.add_probes(probes) == ""
    sent = []
    for _ in range(len(paths)):
        assert desk.probe_step()
        if (region := desk.region_due(now_s=len(sent) * 10.0)) is not None:
            sent.append(region)
    assert not desk.probe_step(), "the sweep is complete"
    assert [r.complete for r in sent] == [False] * (len(sent) - 1) + [True], "as the sweep goes, then once complete"
    assert desk.region_due(now_s=2000.0) is None, "the complete region goes once"
    region = PathRegion.decode(sent[-1].encode())
    previews = [desk_for(scene).preview(c) for c in paths]
    assert [s == REGION_OK for s in region.state] == [p.ok for p in previews], "the region agrees with the previews"
    assert any(p.ok for p in previews) and not all(p.ok for p in previews), "the scene has both (else the test proves little)"
    for k in np.flatnonzero(region.state == REGION_REFUSED):
        why = region.reasons[region.why[k]]
        assert why.removeprefix("the comb poses are ") in previews[k].reason and "_" not in why, "the preview's plain words, uncounted"
    assert len(set(region.reasons)) == len(region.reasons), "each reason once"
    assert region.plan_ms > 0


def test_the_sweep_waits_while_the_arm_moves_and_for_its_frame(scene):  # noqa: F811
    probes, _ = _probes(scene, 2)
    moving = desk_for(scene, status="moving")
    assert moving.add_probes(probes) == ""
    assert not moving.probe_step() and moving.sweep.next() == 0, "no probe is planned from a moving arm"
    region = moving.region_due(now_s=0.0)
    assert region is not None and list(region.state) == [REGION_UNKNOWN] * 2 and not region.complete
    gone = PathProbes(**{**probes.__dict__, "frame_seq": 1})
    assert "no longer held" in desk_for(scene).add_probes(gone)


def test_a_new_sweep_shows_what_the_one_before_found_until_it_tries_each_cell(scene):  # noqa: F811
    probes, _ = _probes(scene, 4)
    desk = desk_for(scene)
    desk.add_probes(probes)
    while desk.probe_step():
        pass
    done = desk.sweep.region()
    again = PathProbes(**{**probes.__dict__, "probe_id": "q2"})
    desk.add_probes(again)
    carried = desk.region_due(now_s=0.0)
    assert carried.probe_id == "q2" and not carried.complete and not carried.tried.any()
    assert list(carried.state) == list(done.state), "the region does not blink empty between sweeps"
    assert [carried.reasons[w] if w >= 0 else "" for w in carried.why] == [done.reasons[w] if w >= 0 else "" for w in done.why]
    desk.probe_step()
    assert list(desk.sweep.region().tried) == [1, 0, 0, 0]


def test_a_cell_is_a_yes_when_its_last_try_passed_and_a_no_when_its_last_two_failed(scene):  # noqa: F811
    from services.trajectory.region_sweep import RegionSweep

    probes, _ = _probes(scene, 3)
    _, frame, mask, _ = scene
    first = RegionSweep(probes, frame, mask)
    for k, reason in enumerate(["", "the comb poses are out of the arm's reach", ""]):
        first.record(k, reason, 1.0)
    assert list(first.state) == [REGION_OK, REGION_REFUSED, REGION_OK], "a first try stands alone"
    second = RegionSweep(PathProbes(**{**probes.__dict__, "probe_id": "q2"}), frame, mask, before=first)
    for k, reason in enumerate(["", "", "the comb would press into the head"]):
        second.record(k, reason, 1.0)
    assert list(second.state) == [REGION_OK, REGION_OK, REGION_UNKNOWN], "a pass counts; a fail after a pass is not known"
    third = RegionSweep(PathProbes(**{**probes.__dict__, "probe_id": "q3"}), frame, mask, before=second)
    assert list(third.state) == list(second.state), "shown as before until tried"
    third.record(2, "the comb would press into the head", 1.0)
    region = third.region()
    assert region.state[2] == REGION_REFUSED and region.reasons[region.why[2]] == "the comb would press into the head"
