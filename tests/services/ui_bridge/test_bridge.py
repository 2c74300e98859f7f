"""The bridge between bus and pages, driven by scripted bus messages and page messages (no network)."""

import asyncio
import json
import logging
import struct

import cv2
import numpy as np

from common.messages import ArmState, HairMask, RgbdFrame, Stop, UserSettings
from services.ui_bridge import bridge as bridge_module
from services.ui_bridge.bridge import Bridge
from services.ui_bridge.service_health import SERVICE_ROLES
from services.ui_bridge.settings_store import SettingsStore
from tests.services.ui_bridge.session_samples import (
    OFF_HAIR,
    ON_HAIR,
    H,
    K,
    W,
    candidate,
    hair_mask,
    preview,
)
from tests.services.ui_bridge.test_page_client import FakeSocket

LOG = logging.getLogger("test")


class Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def frame(seq, stamp_ns=None):
    rgb = np.full((H, W, 3), 90, np.uint8)
    return RgbdFrame(stamp_ns=stamp_ns if stamp_ns is not None else seq * 33_000_000, seq=seq, source="test", K=K,
                     T_base_cam=np.eye(4), depth_scale=0.001, rgb=rgb, depth=np.zeros((H, W), np.uint16))


def mask_of(f, stamp_ns=None):
    m = hair_mask()
    return HairMask(frame_stamp_ns=f.stamp_ns if stamp_ns is None else stamp_ns, frame_seq=f.seq, mask=m, probability=m * 255, face=m * 0, face_ok=False,
                    plane_ok=True, plane_point=np.zeros(3), plane_normal=np.array([0, 0, -1.0]), infer_ms=1, refine_ms=1)


def make(tmp_path, alive=tuple(SERVICE_ROLES)):
    sent = []
    clock = Clock()
    b = Bridge(lambda topic, msg: sent.append((topic, msg)), SettingsStore(tmp_path / "ui.json"), LOG, clock=clock)
    for name in alive:
        b.on_liveliness(name, True)
    return b, sent, clock


def parse_packet(data):
    n = struct.unpack("<I", data[:4])[0]
    return json.loads(data[4:4 + n]), cv2.imdecode(np.frombuffer(data[4 + n:], np.uint8), cv2.IMREAD_COLOR)


async def showing(b, seq):
    """Frame `seq` with its mask on the bus, and the page's view of it (the header)."""
    f = frame(seq)
    b.on_bus("camera/rgbd", f)
    b.on_bus("hair/mask", mask_of(f))
    return (await shown(b, seq))[0]


async def shown(b, seq):
    """The page's view of frame `seq` (as a page would get it), and the header."""
    got = await b.next_frame(-1)
    assert got is not None and got[0] == seq
    return parse_packet(got[1])


def run(body):
    asyncio.run(body())


def test_one_composition_per_frame_however_many_pages_ask(tmp_path, monkeypatch):
    calls = []
    real = bridge_module.compose
    monkeypatch.setattr(bridge_module, "compose", lambda f, m: calls.append(f.seq) or real(f, m))

    async def body():
        b, _, _ = make(tmp_path)
        f = frame(3)
        b.on_bus("camera/rgbd", f)
        b.on_bus("hair/mask", mask_of(f))
        a, c = await b.next_frame(-1), await b.next_frame(-1)
        assert a == c and calls == [3]
        assert await b.next_frame(3) is None  # the page already has frame 3
        header, image = parse_packet(a[1])
        assert header["seq"] == 3 and header["mask"] is True and (header["w"], header["h"]) == (W, H)
        assert image.shape == (H, W, 3)
        x, y = header["hair"]["point"]
        assert hair_mask()[y, x]
    run(body)


def test_a_stale_mask_is_not_drawn_and_cannot_be_picked_on(tmp_path):
    async def body():
        b, sent, _ = make(tmp_path)
        old = frame(1)
        b.on_bus("hair/mask", mask_of(old))
        f = frame(40)  # 1.3 s after the mask's frame
        b.on_bus("camera/rgbd", f)
        header, _ = await shown(b, 40)
        assert header["mask"] is False
        b.on_page(b.connect(FakeSocket()), json.dumps({"type": "pick", "x": ON_HAIR[0], "y": ON_HAIR[1], "frame_seq": 40}))
        assert sent == [] and "has not been found" in b.session.notice
    run(body)


def test_a_pick_names_the_frame_shown_and_a_pick_off_the_hair_sends_nothing(tmp_path):
    async def body():
        b, sent, _ = make(tmp_path)
        await showing(b, 7)
        page = b.connect(FakeSocket())
        b.on_page(page, json.dumps({"type": "pick", "x": OFF_HAIR[0], "y": OFF_HAIR[1], "frame_seq": 7}))
        assert sent == [] and "not on the hair" in b.session.notice
        b.on_page(page, json.dumps({"type": "pick", "x": ON_HAIR[0], "y": ON_HAIR[1], "frame_seq": 7, "click_id": "c1"}))
        assert [t for t, _ in sent] == ["path/request"] and sent[0][1].frame_seq == 7
    run(body)


def test_the_face_is_never_shown_as_hair_and_a_pick_on_it_sends_nothing(tmp_path):
    from services.ui_bridge.bridge import compose

    f = frame(7)
    m = mask_of(f)
    face = np.zeros_like(m.mask)
    x, y = int(ON_HAIR[0]), int(ON_HAIR[1])
    face[y - 3:y + 4, x - 3:x + 4] = 1  # the mask takes that face for hair
    _, view = compose(f, HairMask(**{**m.__dict__, "face": face, "face_ok": True}))
    assert view.mask[y, x] == 0 and view.mask.sum() == m.mask.sum() - face.sum()

    async def body():
        b, sent, _ = make(tmp_path)
        b.on_bus("camera/rgbd", f)
        b.on_bus("hair/mask", HairMask(**{**m.__dict__, "face": face, "face_ok": True}))
        await shown(b, 7)
        page = b.connect(FakeSocket())
        b.on_page(page, json.dumps({"type": "pick", "x": ON_HAIR[0], "y": ON_HAIR[1], "frame_seq": 7}))
        assert sent == [] and "not on the hair" in b.session.notice
    run(body)


def test_the_live_view_pauses_while_a_pick_waits_for_its_answer_and_not_longer(tmp_path):
    """While the planner and the trajectory service work on a pick (at most hold_view_s), no new
    view goes to the pages; the answer, or the end of the hold, lets the next one through."""
    async def body():
        b, sent, clock = make(tmp_path)
        await showing(b, 7)
        page = b.connect(FakeSocket())
        for answered in (True, False):
            sent.clear()
            b.on_page(page, json.dumps({"type": "pick", "x": ON_HAIR[0], "y": ON_HAIR[1], "frame_seq": 7}))
            request = sent[0][1]
            b.on_bus("camera/rgbd", frame(8))
            clock.t += 0.1
            assert await b.next_frame(7) is None, "held while the pick waits"
            if answered:
                b.on_bus("path/candidate", candidate(request))
                assert await b.next_frame(7) is None, "a path alone is not the arm's answer"
                b.on_bus("arm/trajectory", preview(request))
            else:
                clock.t += b.hold_view_s
            got = await b.next_frame(7)
            assert got is not None and got[0] == 8
            b.on_page(page, json.dumps({"type": "try_another"}))
    run(body)


def test_a_down_service_blocks_picking_and_is_named(tmp_path):
    async def body():
        b, sent, _ = make(tmp_path, alive=set(SERVICE_ROLES) - {"planner"})
        await showing(b, 7)
        b.on_page(b.connect(FakeSocket()), json.dumps({"type": "pick", "x": ON_HAIR[0], "y": ON_HAIR[1], "frame_seq": 7,
                                                       "click_id": "c5"}))
        assert sent == [] and "planner" in b.session.notice
        assert b.session.snapshot()["answers"] == "c5", "the refusal names the pick it answers"
    run(body)


def test_stop_is_published_first_even_amid_malformed_messages(tmp_path):
    async def body():
        b, sent, _ = make(tmp_path)
        page = b.connect(FakeSocket())
        for junk in ("not json", "[]", '{"no": "type"}', '{"type": "pick", "x": "left"}', '{"type": "pick", "x": NaN, "y": 1, "frame_seq": 1}',
                     '{"type": "teleport"}'):
            b.on_page(page, junk)
        assert sent == []
        b.on_page(page, '{"type": "stop"}')
        assert len(sent) == 1 and sent[0][0] == "arm/stop"
        assert isinstance(sent[0][1], Stop) and sent[0][1].reason == "STOP pressed on the web page"
    run(body)


def test_settings_change_is_saved_published_and_shown_on_every_page(tmp_path):
    async def body():
        b, sent, _ = make(tmp_path)
        one, two = FakeSocket(), FakeSocket()
        p1, p2 = b.connect(one), b.connect(two)
        b.on_page(p1, json.dumps({"type": "settings", "values": {"force_limit_n": 3.0, "method": "mesh"}}))
        assert [t for t, _ in sent] == ["ui/settings"]
        us = sent[0][1]
        assert isinstance(us, UserSettings) and (us.force_limit_n, us.method) == (3.0, "mesh")
        assert json.loads((tmp_path / "ui.json").read_text())["force_limit_n"] == 3.0
        assert SettingsStore(tmp_path / "ui.json").load()[0].method == "mesh"
        assert json.loads(p2._slots["settings"])["values"]["method"] == "mesh"
        b.on_page(p1, json.dumps({"type": "settings", "values": {"force_limit_n": 40}}))
        assert len(sent) == 1  # refused: nothing published
        assert "above the maximum" in json.loads(p1._slots["settings"])["error"]
        assert json.loads(p2._slots["settings"])["error"] == ""
        b.every_second()
        assert [t for t, _ in sent] == ["ui/settings", "ui/settings"] and sent[1][1].force_limit_n == 3.0
    run(body)


def test_heartbeat_follows_the_accepting_pages_pings(tmp_path):
    async def body():
        b, sent, clock = make(tmp_path)
        await showing(b, 7)
        page, other = b.connect(FakeSocket()), b.connect(FakeSocket())
        b.on_page(page, json.dumps({"type": "pick", "x": ON_HAIR[0], "y": ON_HAIR[1], "frame_seq": 7}))
        req = sent[-1][1]
        b.on_bus("path/candidate", candidate(req))
        b.on_bus("arm/trajectory", preview(req))
        p = preview(req)
        b.on_page(page, json.dumps({"type": "accept", "trajectory_id": p.trajectory_id, "content_hash": p.content_hash}))
        assert sent[-1][0] == "arm/decision" and sent[-1][1].content_hash == p.content_hash
        sent.clear()
        for _ in range(3):
            clock.t += 0.1
            b.on_page(page, '{"type": "ping"}')
            b.tick()
        assert [t for t, _ in sent] == ["ui/heartbeat"] * 3
        sent.clear()
        for _ in range(9):  # only the other page pings now: 0.125 ... 1.125 s since the accepting page's
            clock.t += 0.125
            b.on_page(other, '{"type": "ping"}')
            b.tick()
        assert [t for t, _ in sent] == ["ui/heartbeat", "ui/heartbeat", "arm/stop"]
    run(body)


def test_arm_updates_are_throttled_and_carry_the_comb_pixel(tmp_path):
    async def body():
        b, _, clock = make(tmp_path)
        b.on_bus("camera/rgbd", frame(1))
        page = b.connect(FakeSocket())
        page._slots.clear()
        state = ArmState(backend="sim", q=np.array([0.3, 2.9, 1.3, -2.1, 1.4, 1.2]), dq=np.zeros(6), force_n=1.25, status="moving")
        b.on_bus("arm/state", state)
        first = json.loads(page._slots.pop("arm"))
        clock.t += 0.01
        b.on_bus("arm/state", state)
        assert "arm" not in page._slots  # 10 ms later: not worth a message
        clock.t += 0.05
        b.on_bus("arm/state", state)
        assert "arm" in page._slots
        assert first["known"] and first["force_n"] == 1.25 and first["status"] == "moving" and len(first["comb_px"]) == 2
        clock.t += 2.0
        assert b._arm_message()["known"] is False
    run(body)


def test_the_arm_message_says_where_the_head_is_against_where_the_arm_was_set_up_for(tmp_path):
    from common.messages import HeadEstimate

    home = (0.0, 0.05, 0.6)  # in front of the test camera (T_base_cam = identity)
    clock = Clock()
    b = Bridge(lambda topic, msg: None, SettingsStore(tmp_path / "ui.json"), LOG, clock=clock, head_centre_m=home)
    b.on_bus("camera/rgbd", frame(1))
    assert b._arm_message()["head"] is None  # no head reference: nothing tracked
    seen = HeadEstimate(frame_stamp_ns=1, frame_seq=1, ok=True, centre_m=np.array([0.0, 0.05, 0.624]), motion=np.eye(4),
                        matched=400, rms_m=0.002)
    b.on_bus("head/estimate", seen)
    head = b._arm_message()["head"]
    assert head["ok"] and head["off_mm"] == 24.0
    u, v = K[0, 0] * 0.0 / 0.624 + K[0, 2], K[1, 1] * 0.05 / 0.624 + K[1, 2]
    assert np.allclose(head["px"], [u, v], atol=0.1)
    lost = HeadEstimate(frame_stamp_ns=2, frame_seq=2, ok=False, centre_m=np.array(home), motion=np.eye(4), matched=40,
                        rms_m=0.0, reason="too little hair matched the reference (40 points)")
    b.on_bus("head/estimate", lost)
    head = b._arm_message()["head"]
    assert not head["ok"] and head["px"] is None and "too little hair" in head["reason"]
    clock.t += 2.0
    assert b._arm_message()["head"] is None  # an estimate a second old is none


def test_the_page_says_when_the_arm_applies_other_settings_than_its_own(tmp_path):
    """Issue 25: ui/settings from another process set 15 N on the arm; the page still showed 5 N."""
    async def body():
        b, _, clock = make(tmp_path)
        page = b.connect(FakeSocket())

        def arm(limit):
            return ArmState(backend="sim", q=np.zeros(6), dq=np.zeros(6), force_n=0.0, status="idle", force_limit_n=limit)
        b.on_bus("arm/state", arm(5.0))
        assert b._arm_message()["settings_warning"] == "" and b._arm_message()["force_limit_n"] == 5.0
        b.on_bus("arm/state", arm(15.0))
        assert b._arm_message()["settings_warning"] == "", "a change on its way is not a warning"
        clock.t += 2.0
        b.on_bus("arm/state", arm(15.0))
        shown = b._arm_message()
        assert "15.0 N, not the 5.0 N" in shown["settings_warning"] and shown["force_limit_n"] == 15.0
        b.on_bus("arm/state", arm(5.0))
        assert b._arm_message()["settings_warning"] == ""
        assert page is not None
    run(body)


def test_every_page_gets_the_can_start_region_and_loses_it_when_stale(tmp_path):
    from common.messages import PathRegion

    async def body():
        b, _, clock = make(tmp_path)
        page = b.connect(FakeSocket())
        assert json.loads(page._slots["region"]) == {"type": "region", "known": False}
        region = PathRegion(frame_stamp_ns=1, frame_seq=5, probe_id="q", cell_px=20,
                            starts=np.array([[105, 47], [125, 41], [150, 90]], np.float32), state=np.array([1, 2, 1], np.uint8),
                            why=np.array([-1, 0, -1], np.int16), tried=np.array([1, 1, 1], np.uint8), reasons=["the comb poses are past a joint's limit"], complete=False)
        b.on_bus("path/region", region)
        shown = json.loads(page._slots["region"])
        assert shown["known"] and shown["ok"] == [[100, 40], [140, 80]], "the ok cells' corners; the refused one is not drawn"
        assert (shown["tried"], shown["probes"], shown["complete"], shown["cell_px"]) == (3, 3, False, 20)
        assert json.loads(b.connect(FakeSocket())._slots["region"])["ok"] == shown["ok"], "a page that opens later gets it"
        clock.t += 61.0
        b.every_second()
        assert json.loads(page._slots["region"]) == {"type": "region", "known": False}
    run(body)
