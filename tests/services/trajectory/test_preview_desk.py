"""The trajectory service's logic on a rendered simulated frame: previews, hashes and refusals."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pytest

from common.hair_plane import fit_hair_plane, hair_points
from common.jaco import model as jm
from common.jaco.limits import FaceKeepOut, validate
from common.jaco.safety_settings import SafetySettings
from common.messages import ArmState, HairMask, PathCandidate, RgbdFrame, trajectory_hash
from services.planner.frame_planner import FramePlanner
from services.trajectory.preview_desk import PreviewDesk
from sim_world.settings import SimSettings, build_world


@pytest.fixture(scope="module")
def scene():
    world = build_world(SimSettings(view="left", motion=0.0))
    f = world.render("left", 0.0)
    frame = RgbdFrame(stamp_ns=10, seq=3, source="sim", K=f.K, T_base_cam=f.T_base_cam, depth_scale=0.001,
                      rgb=f.rgb, depth=f.depth_mm)
    plane = fit_hair_plane(hair_points(f.hair_mask, f.depth_mm, f.K, 0.001))
    mask = HairMask(frame_stamp_ns=10, frame_seq=3, mask=f.hair_mask.astype(np.uint8),
                    probability=f.hair_mask.astype(np.uint8) * 255, face=np.zeros_like(f.depth_mm, np.uint8), face_ok=True,
                    plane_ok=True, plane_point=plane.point,
                    plane_normal=plane.normal, infer_ms=0, refine_ms=0)
    return f, frame, mask, FramePlanner(f.rgb, f.hair_mask)


def desk_for(scene, status="idle") -> PreviewDesk:
    _, frame, mask, _ = scene
    desk = PreviewDesk(SafetySettings())
    desk.add_frame(frame)
    desk.add_mask(mask)
    desk.arm = ArmState(backend="sim", q=jm.HOME_Q.copy(), dq=np.zeros(6), force_n=0.0, status=status)
    return desk


def candidates(scene):
    f, _, _, planner = scene
    ys, xs = np.nonzero(f.hair_mask)
    for py in (15, 30, 50):
        for px in (30, 50, 70):
            start = (float(np.percentile(xs, px)), float(np.percentile(ys, py)))
            if not f.hair_mask[int(start[1]), int(start[0])]:
                continue
            for flip in (False, True):
                r = planner.plan(start, "straight", flip=flip)
                yield PathCandidate(frame_stamp_ns=10, frame_seq=3, request_id="r", path_id=f"p{px}{py}{flip}",
                                    ok=True, method="straight", points=r.points.astype(np.float32))


def test_an_ok_preview_is_valid_hashed_and_starts_at_the_arm(scene):
    desk = desk_for(scene)
    previews = [desk.preview(c) for c in candidates(scene)]
    good = [p for p in previews if p.ok]
    assert good, "no click on the left view gave a plannable stroke: " + "; ".join(p.reason for p in previews[:3])
    p = good[0]
    assert p.content_hash == trajectory_hash(p.trajectory_id, p.dt, p.q, p.comb_poses)
    times = np.arange(len(p.q)) * p.dt
    assert validate(times, p.q, desk.planner.tool, SafetySettings().limits(0.05), jm.HOME_Q) == []
    assert np.allclose(p.q[0], jm.HOME_Q, atol=1e-6) and np.allclose(p.q[-1], p.q[-2], atol=1e-6)
    assert p.frame_seq == 3 and p.duration_s == pytest.approx((len(p.q) - 1) * p.dt, abs=p.dt)
    assert all(0 < g.expected_force_n < 1000 for g in good), "the comb's expected force is estimated"
    for failed in (p for p in previews if not p.ok):
        assert failed.reason.startswith("the arm cannot comb this path: ")
        assert "_" not in failed.reason.split(": ", 1)[1], "plain words, not codes"


def test_refusals_say_why(scene):
    c = next(iter(candidates(scene)))
    desk = desk_for(scene)
    desk.arm = None
    assert "has not reported" in desk.preview(c).reason
    assert "still moving" in desk_for(scene, status="moving").preview(c).reason
    other = PathCandidate(frame_stamp_ns=10, frame_seq=1, request_id="r", path_id="x", ok=True, method="image",
                          points=c.points)
    assert "no longer held" in desk_for(scene).preview(other).reason
    flat = desk_for(scene)
    flat.history.add_mask(HairMask(**{**scene[2].__dict__, "plane_ok": False}))
    assert "hair plane" in flat.preview(c).reason


def test_a_path_over_the_face_region_is_refused_whoever_sent_it(scene):
    c = next(iter(candidates(scene)))
    desk = desk_for(scene)
    face = np.zeros_like(scene[2].face)
    middle = c.points[len(c.points) // 2].astype(int)
    face[middle[1] - 2:middle[1] + 3, middle[0] - 2:middle[0] + 3] = 1
    desk.history.add_mask(HairMask(**{**scene[2].__dict__, "face": face}))
    assert desk.preview(c).reason == "the path goes over the person's face: start higher on the hair, away from the face"


def test_comb_poses_in_the_face_keep_out_are_refused_in_plain_words(scene):
    good = next(p for p in (desk_for(scene).preview(c) for c in candidates(scene)) if p.ok)
    c = next(c for c in candidates(scene) if c.path_id == good.path_id)
    stroke_point = good.comb_poses[len(good.comb_poses) // 2, :3, 3]

    @dataclass(kw_only=True)
    class FaceOnTheStroke(SafetySettings):  # a person whose face is where that stroke goes
        def limits(self, comb_speed_m_s, head_centre=None):
            return replace(super().limits(comb_speed_m_s, head_centre), face=FaceKeepOut(stroke_point - [0.12, 0.0, 0.0]))

    desk = desk_for(scene)
    desk.safety = FaceOnTheStroke()
    refused = desk.preview(c)
    assert not refused.ok and "the comb would go over the face" in refused.reason


def test_the_ready_configuration_is_found_when_the_mask_arrives_not_at_the_click(scene):
    _, _, mask, _ = scene
    desk = desk_for(scene)
    assert desk.prepare(mask) and desk.ready.computed == 1  # searched once, before any click
    assert not desk.prepare(mask)  # known now
    previews = [desk.preview(c) for c in candidates(scene)]
    assert any(p.ok for p in previews) and desk.ready.computed == 1  # no click searched again
    assert desk.last_profile is not None and "ik" in desk.last_profile.ms
    assert not desk_for(scene, status="moving").prepare(mask)


def test_with_follow_head_previews_wait_for_the_head_and_say_where_they_were_planned(scene):
    from common.messages import HeadEstimate

    desk = desk_for(scene)
    desk.safety = SafetySettings(follow_head=True)
    c = next(candidates(scene))
    assert "no recent head estimate" in desk.preview(c, now_s=10.0).reason
    moved = desk.safety.head_centre + [0.0, 0.2, 0.0]
    desk.add_head(HeadEstimate(frame_stamp_ns=1, frame_seq=1, ok=True, centre_m=moved, motion=np.eye(4), matched=500), 10.0)
    assert "not where the arm was set up for" in desk.preview(c, now_s=10.1).reason
    here = desk.safety.head_centre + [0.0, 0.0, 0.004]
    desk.add_head(HeadEstimate(frame_stamp_ns=1, frame_seq=1, ok=True, centre_m=here, motion=np.eye(4), matched=500), 10.0)
    previews = [desk.preview(c, now_s=10.1) for c in candidates(scene)]
    good = [p for p in previews if p.ok]
    assert good and all(np.allclose(p.head_centre_m, here) for p in good)
    assert "no recent head estimate" in desk.preview(c, now_s=11.0).reason


def test_with_follow_head_the_ready_configuration_is_not_searched_again_for_every_sway(scene):
    """Every frame's estimate places the head a little elsewhere; the ready configuration (an IK
    seed and via point) is reused within 2 cm of the head it was found for."""
    from common.messages import HeadEstimate

    _, _, mask, _ = scene
    desk = desk_for(scene)
    desk.safety = SafetySettings(follow_head=True)
    home = desk.safety.head_centre

    def seen(offset, at):
        desk.add_head(HeadEstimate(frame_stamp_ns=1, frame_seq=1, ok=True, centre_m=home + offset, motion=np.eye(4),
                                   matched=500), at)

    seen([0.0, 0.0, 0.001], 10.0)
    assert desk.prepare(mask, now_s=10.0) and desk.ready.computed == 1
    for k, sway in enumerate(([0.002, 0.0, 0.0], [0.0, -0.003, 0.002], [0.0, 0.012, 0.0])):
        seen(sway, 10.0 + k / 30)
        assert np.allclose(desk.head_centre(10.0 + k / 30)[0], home + sway)  # plans are made around this head
        assert not desk.prepare(mask, now_s=10.0 + k / 30)
    seen([0.0, 0.03, 0.0], 10.2)
    assert desk.prepare(mask, now_s=10.2) and desk.ready.computed == 2  # 3 cm: searched for this head
    previews = [desk.preview(c, now_s=10.2) for c in candidates(scene)]
    assert any(p.ok for p in previews) and all(np.allclose(p.head_centre_m, home + [0.0, 0.03, 0.0]) for p in previews if p.ok)
