"""The planner service's logic on arrays, and the service itself as a process on the bus."""

from __future__ import annotations

import signal
import subprocess
import time

import numpy as np
import pytest

from common.bus import open_bus
from common.messages import HairMask, PathCandidate, PathRequest, RgbdFrame
from services.planner.planning_desk import DeskSettings, PlanningDesk
from studies.synthetic_hair import draw_hair, wavy_field
from tests.conftest import REPO, hairbot

from .conftest import KINECT_K, sphere_depth

T0 = 1_800_000_000_000_000_000


@pytest.fixture(scope="module")
def scene():
    hair = draw_hair(wavy_field(), seed=4)
    mask = np.zeros((480, 640), np.uint8)
    mask[40:440, 120:520] = 1
    rgb = np.repeat(hair.grey[:, :, None], 3, axis=2)
    depth = (sphere_depth(radius=0.5, distance=1.2) * 1000).astype(np.uint16)
    return rgb, mask, depth


def frame(scene, seq: int, stamp_ns: int) -> RgbdFrame:
    rgb, _, depth = scene
    return RgbdFrame(stamp_ns=stamp_ns, seq=seq, source="test", K=KINECT_K, T_base_cam=np.eye(4), depth_scale=0.001,
                     rgb=rgb, depth=depth)


def mask_of(scene, frame_seq: int, frame_stamp_ns: int) -> HairMask:
    m = scene[1]
    return HairMask(frame_stamp_ns=frame_stamp_ns, frame_seq=frame_seq, mask=m, probability=m * 255, face=m * 0, face_ok=True, plane_ok=False,
                    plane_point=np.zeros(3), plane_normal=np.array([0, 0, -1.0]), infer_ms=0, refine_ms=0)


def test_paths_for_each_method_and_the_frame_they_came_from(scene):
    desk = PlanningDesk()
    desk.add_frame(frame(scene, 7, T0))
    desk.add_mask(mask_of(scene, 7, T0))
    for method in ("image", "straight", "mesh"):
        c = desk.answer(PathRequest(request_id=method, x=320.0, y=100.0, method=method))
        assert c.ok, c.reason
        assert (c.frame_seq, c.frame_stamp_ns, c.request_id, c.method) == (7, T0, method, method)
        assert len(c.points) >= 5 and c.points[-1][1] > c.points[0][1], "down along the hair"
        assert np.all(scene[1][c.points[:, 1].astype(int).clip(0, 479), c.points[:, 0].astype(int).clip(0, 639)] == 1)


def test_strokes_end_at_their_length_on_the_hair(scene):
    """The scene's hair is 400 px (~0.9 m) tall on a 0.5 m sphere at 1.2 m: uncapped strokes run far
    longer than one stroke of the arm. The cut is checked against an independent back-projection
    of the answer's own points."""
    rgb, mask, depth = scene
    lengths = {}
    for cap in (0.1, 1.0):
        desk = PlanningDesk(DeskSettings(max_stroke_m=cap))
        desk.add_frame(frame(scene, 7, T0))
        desk.add_mask(mask_of(scene, 7, T0))
        c = desk.answer(PathRequest(request_id="cap", x=320.0, y=60.0))
        assert c.ok, c.reason
        x, y = c.points[:, 0], c.points[:, 1]
        z = depth[y.round().astype(int), x.round().astype(int)] * 0.001
        xyz = np.column_stack([(x - KINECT_K[0, 2]) * z / KINECT_K[0, 0], (y - KINECT_K[1, 2]) * z / KINECT_K[1, 1], z])
        lengths[cap] = float(np.sum(np.linalg.norm(np.diff(xyz, axis=0), axis=1)))
        if cap == 0.1:
            assert c.stop_reason == "max_length_m" and c.params["max_stroke_m"] == 0.1
    assert 0.085 < lengths[0.1] <= 0.102, "cut within one 6 px step (~1.4 cm here) of the cap"
    assert lengths[1.0] > 0.3, "an uncapped stroke on this scene is long: the cut above did something"


def desk_ready_on_frame_20(scene, **settings) -> PlanningDesk:
    """A desk refreshing on every chance, with frame 20's field built and ready."""
    desk = PlanningDesk(DeskSettings(field_hz=1000.0, **settings))
    desk.add_frame(frame(scene, 20, T0))
    desk.add_mask(mask_of(scene, 20, T0))
    assert desk.refresh()
    return desk


def test_a_click_near_the_ready_frame_is_planned_on_it(scene):
    desk = desk_ready_on_frame_20(scene)
    desk.add_frame(frame(scene, 21, T0 + 400_000_000))
    desk.add_frame(frame(scene, 30, T0 + 800_000_000))
    desk.add_mask(mask_of(scene, 30, T0 + 800_000_000))
    near = desk.answer(PathRequest(request_id="near", x=320, y=100, frame_seq=21))
    assert near.ok and (near.frame_seq, near.frame_stamp_ns) == (20, T0), "0.4 s away: the ready field is used"
    far = desk.answer(PathRequest(request_id="far", x=320, y=100, frame_seq=30))
    assert far.ok and far.frame_seq == 30, "0.8 s away: planned on the frame named"


def test_a_request_is_answered_on_the_ready_field_while_the_next_is_being_built(scene):
    desk = desk_ready_on_frame_20(scene)
    desk.add_frame(frame(scene, 21, T0 + 100_000_000))
    desk.add_mask(mask_of(scene, 21, T0 + 100_000_000))
    job = desk.refresh_job(now=time.monotonic() + 1)  # frame 21's field: built elsewhere, not yet done
    assert job is not None
    c = desk.answer(PathRequest(request_id="during", x=320, y=100, frame_seq=21))
    assert c.ok and c.frame_seq == 20, "planned on the ready field, without building one for frame 21"
    built = job()
    desk.add_frame(frame(scene, 22, T0 + 200_000_000))
    desk.add_mask(mask_of(scene, 22, T0 + 200_000_000))
    newer = desk.refresh_job(now=time.monotonic() + 2)()
    desk.install(newer)
    desk.install(built)  # finished late: it does not replace the newer field
    assert desk.answer(PathRequest(request_id="after", x=320, y=100, frame_seq=22)).frame_seq == 22
    assert desk.refresh_job(now=time.monotonic() + 3) is None, "the latest frame's field is ready: nothing to do"


def test_the_refresh_builds_the_frame_the_page_shows(scene):
    """The newest frame with the newest mask within the lag, as the page tints it, not the newest
    frame that has a mask of its own: a click on the page's frame then finds its field ready."""
    desk = desk_ready_on_frame_20(scene)
    for seq in (21, 22, 23):  # the segmenter has not caught up: no masks of their own
        desk.add_frame(frame(scene, seq, T0 + (seq - 20) * 100_000_000))
    desk.install(desk.refresh_job(now=time.monotonic() + 1)())
    c = desk.answer(PathRequest(request_id="page", x=320, y=100, frame_seq=23))
    assert c.ok and c.frame_seq == 23, "frame 23's field, with frame 20's mask, was ready"


def test_without_a_mask_for_the_newest_frame_the_newest_masked_one_is_refreshed(scene):
    desk = PlanningDesk(DeskSettings(field_hz=1000.0))
    desk.add_frame(frame(scene, 20, T0))
    desk.add_mask(mask_of(scene, 20, T0))
    desk.add_frame(frame(scene, 30, T0 + 1_000_000_000))  # 1 s on: past the mask lag
    job = desk.refresh_job()
    assert job is not None
    desk.install(job())
    assert desk.answer(PathRequest(request_id="masked", x=320, y=100, frame_seq=20)).frame_seq == 20


def test_refreshes_wait_for_the_sent_paths_trajectory_answer(scene):
    desk = desk_ready_on_frame_20(scene, hold_field_s=0.3)
    desk.add_frame(frame(scene, 21, T0 + 100_000_000))
    desk.add_mask(mask_of(scene, 21, T0 + 100_000_000))
    now = time.monotonic() + 1
    sent = desk.answer(PathRequest(request_id="click", x=320, y=100, frame_seq=21), now=now)
    assert sent.ok
    assert desk.refresh_job(now=now + 0.1) is None, "held: the trajectory service is planning this path"
    desk.release("another path")
    assert desk.refresh_job(now=now + 0.1) is None, "only that path's answer ends the hold"
    desk.release(sent.path_id)
    assert desk.refresh_job(now=now + 0.1) is not None, "answered: frame 21's field is due"
    desk.answer(PathRequest(request_id="again", x=320, y=100, frame_seq=21), now=now + 0.2)
    assert desk.refresh_job(now=now + 0.45) is None
    assert desk.refresh_job(now=now + 0.55) is not None, "no answer: the hold ends after hold_field_s"
    refused = desk.answer(PathRequest(request_id="off", x=5, y=5, frame_seq=21), now=now + 0.6)
    assert not refused.ok and desk.refresh_job(now=now + 0.7) is not None, "no path sent: nothing to wait for"


def test_reasons_instead_of_silence(scene):
    desk = PlanningDesk(DeskSettings(history_s=1.0))
    assert "no camera frame" in desk.answer(PathRequest(request_id="a", x=1, y=1)).reason
    desk.add_frame(frame(scene, 1, T0))
    c = desk.answer(PathRequest(request_id="b", x=320, y=100))
    assert not c.ok and "no hair mask" in c.reason and c.frame_seq == 1
    desk.add_mask(mask_of(scene, 1, T0))
    c = desk.answer(PathRequest(request_id="c", x=10, y=10))
    assert not c.ok and "not on the hair" in c.reason and c.params["error"] == "start_outside_hair"
    for seq in range(2, 40):
        desk.add_frame(frame(scene, seq, T0 + seq * 33_000_000))
    c = desk.answer(PathRequest(request_id="d", x=320, y=100, frame_seq=1))
    assert not c.ok and "no longer held" in c.reason
    c = desk.answer(PathRequest(request_id="e", x=320, y=100, frame_seq=39))
    assert not c.ok and "no hair mask for frame 39" in c.reason, "the only mask is too old for this frame"


def test_the_clicked_frame_uses_the_newest_mask_before_it(scene):
    desk = PlanningDesk(DeskSettings(reuse_field_s=0.0))
    desk.add_frame(frame(scene, 10, T0))
    desk.add_mask(mask_of(scene, 10, T0))
    desk.add_frame(frame(scene, 11, T0 + 33_000_000))
    c = desk.answer(PathRequest(request_id="x", x=320, y=100, frame_seq=11))
    assert c.ok and c.frame_seq == 11
    latest = desk.answer(PathRequest(request_id="y", x=320, y=100))
    assert latest.ok and latest.frame_seq == 10, "no frame named: the latest frame that has its own mask"


def test_the_service_answers_on_the_topic_and_as_a_query(router_env, bus_settings, scene):
    proc = subprocess.Popen(hairbot("run", "planner"), cwd=REPO, env=router_env)
    try:
        with open_bus(bus_settings, "test", alive=False) as bus:
            deadline = time.monotonic() + 60
            while "planner" not in bus.alive_services():
                assert time.monotonic() < deadline and proc.poll() is None
                time.sleep(0.1)
            candidates = bus.inbox("path/candidate")
            frames, masks = bus.publisher("camera/rgbd"), bus.publisher("hair/mask")
            for attempt in range(50):  # frames are best effort, as from a camera: send until one is held
                f = frame(scene, 0, time.time_ns())
                frames.put(f)
                masks.put(mask_of(scene, f.seq, f.stamp_ns))
                time.sleep(0.1)
                reply = bus.request("path/request", PathRequest(request_id="q1", x=320, y=100), PathCandidate, timeout=10)
                if reply.ok:
                    break
                assert "no camera frame" in reply.reason or "no hair mask" in reply.reason
                candidates.get(timeout=1)  # the published copy of that refusal
            assert reply.ok and reply.request_id == "q1" and reply.frame_seq == f.seq
            bus.publisher("path/request").put(PathRequest(request_id="p1", x=5, y=5))
            got, deadline = [], time.monotonic() + 20
            while len(got) < 2 and time.monotonic() < deadline:
                r = candidates.get(timeout=1)
                if r:
                    got.append(r.message)
        assert [g.request_id for g in got] == ["q1", "p1"]
        assert got[0].ok and not got[1].ok and "not on the hair" in got[1].reason
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(10)
