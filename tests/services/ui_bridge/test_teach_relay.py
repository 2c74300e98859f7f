"""The Teach mode through the bridge, no network: page messages become TeachRequests (or a note
saying why not), teach/frame and teach/state reach the pages, and combing waits only while the
segmenter says the machine cannot keep the live rate."""

from __future__ import annotations

import base64
import json

import cv2
import numpy as np
import pytest

from common.messages import TeachFrame, TeachRequest, TeachState
from services.ui_bridge.teach_relay import COMB_GOES_ON, COMB_WAITS, mask_from_data_url, png_data_url, state_message
from tests.services.ui_bridge.session_samples import ON_HAIR, H, W
from tests.services.ui_bridge.test_bridge import make, run, showing
from tests.services.ui_bridge.test_page_client import FakeSocket


def _state(**kw):
    return TeachState(**({"profile": "default", "weights": "shipped", "status": "idle"} | kw))


def _slot(page, kind):
    return json.loads(page._slots[kind])


def test_masks_round_trip_as_png_data_urls_and_bad_ones_are_named():
    mask = np.zeros((H, W), bool)
    mask[10:50, 20:90] = True
    assert (mask_from_data_url(png_data_url(mask), (H, W)) == mask).all()
    rgba = np.zeros((H, W, 4), np.uint8)
    rgba[..., :3] = mask[..., None] * 255  # a canvas's export: opaque, white where the hair is
    rgba[..., 3] = 255
    rgba[:5, :, :3] = 255  # white but transparent: not hair
    rgba[:5, :, 3] = 0
    url = "data:image/png;base64," + base64.b64encode(cv2.imencode(".png", rgba)[1].tobytes()).decode()
    assert (mask_from_data_url(url, (H, W)) == mask).all()
    for bad, why in (("data:image/jpeg;base64,AAAA", "PNG data URL"), (42, "PNG data URL"),
                     ("data:image/png;base64,AAAA", "readable PNG"), (png_data_url(mask[:10]), f"the frame {W}x{H}")):
        with pytest.raises(ValueError, match=why):
            mask_from_data_url(bad, (H, W))


def test_page_teach_messages_become_requests_for_the_profile(tmp_path):
    async def body():
        b, sent, _ = make(tmp_path)
        page = b.connect(FakeSocket())
        b.on_page(page, json.dumps({"type": "settings", "values": {"profile": "ada"}}))
        await showing(b, 7)
        sent.clear()
        b.on_page(page, json.dumps({"type": "teach", "op": "capture", "frame_seq": 7}))
        (topic, req), = sent
        assert topic == "teach/request" and isinstance(req, TeachRequest) and (req.op, req.profile, req.frame_seq) == ("capture", "ada", 7)
        b.on_page(page, json.dumps({"type": "teach", "op": "capture", "frame_seq": 99}))
        assert len(sent) == 1 and "no longer held" in _slot(page, "teach_note")["text"]

        rgb = np.zeros((H, W, 3), np.uint8)
        mask = np.zeros((H, W), np.uint8)
        mask[5:20, 5:30] = 1
        b.on_bus("teach/frame", TeachFrame(request_id=req.request_id, frame_id="f1", kind="captured", rgb=rgb, mask=mask))
        shown = _slot(page, "teach_frame")
        assert shown["frame_id"] == "f1" and shown["rgb"].startswith("data:image/jpeg") and (shown["w"], shown["h"]) == (W, H)
        assert (mask_from_data_url(shown["mask"], (H, W)) == mask.astype(bool)).all()

        b.on_page(page, json.dumps({"type": "teach", "op": "correct", "frame_id": "f1", "mask_png": png_data_url(~mask.astype(bool))}))
        topic, req = sent[-1]
        assert req.op == "correct" and req.frame_id == "f1" and (req.mask == 1 - mask).all()
        before = len(sent)
        b.on_page(page, json.dumps({"type": "teach", "op": "correct", "frame_id": "f2", "mask_png": png_data_url(mask)}))
        b.on_page(page, json.dumps({"type": "teach", "op": "suggest", "frame_id": "f1", "mask_png": "junk"}))
        b.on_page(page, json.dumps({"type": "teach", "op": "teleport"}))
        assert len(sent) == before and "Not sent" in _slot(page, "teach_note")["text"]
        for op in ("train", "cancel", "keep", "restore"):
            b.on_page(page, json.dumps({"type": "teach", "op": op}))
            assert sent[-1][1].op == op and sent[-1][1].profile == "ada"
    run(body)


def test_combing_waits_only_while_the_machine_cannot_train_and_keep_the_rate(tmp_path):
    async def body():
        b, sent, clock = make(tmp_path)
        page = b.connect(FakeSocket())
        await showing(b, 7)
        b.on_bus("teach/state", _state(status="training", comb_ok=True))
        assert _slot(page, "teach")["comb_note"] == COMB_GOES_ON
        b.on_bus("teach/state", _state(status="training", comb_ok=False))
        assert _slot(page, "teach")["comb_note"] == COMB_WAITS
        sent.clear()
        b.on_page(page, json.dumps({"type": "pick", "x": ON_HAIR[0], "y": ON_HAIR[1], "frame_seq": 7, "click_id": "c1"}))
        assert sent == [] and "segmenter learns" in b.session.notice
        clock.t += 5  # the segmenter went quiet: its old word no longer holds combing back
        b.on_page(page, json.dumps({"type": "pick", "x": ON_HAIR[0], "y": ON_HAIR[1], "frame_seq": 7, "click_id": "c2"}))
        assert [t for t, _ in sent] == ["path/request"]
    run(body)


def test_the_state_for_the_page():
    assert state_message(None) == {"type": "teach", "known": False}
    shown = state_message(_state(status="trained", iou_before=0.8123, iou_after=0.9456, corrected=["a", "b"], frames=["a", "b", "c"]))
    assert shown["iou_before"] == 0.812 and shown["iou_after"] == 0.946 and shown["comb_note"] == ""
    assert state_message(_state())["iou_before"] is None
