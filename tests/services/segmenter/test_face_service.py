"""hair/mask's face region end to end: the sim camera (front view, a still person) and the
segmenter as processes on a real router, the region judged against the simulator's own face."""

from __future__ import annotations

import time

import pytest

from common.bus import open_bus
from sim_world.face_truth import face_truth
from sim_world.settings import SimSettings, build_world

from .test_head_estimate_service import start, stop


@pytest.mark.timeout(240)
def test_the_segmenter_publishes_the_face_where_the_simulated_face_is(router_env, bus_settings):
    still = ("--set", "sim.view=front", "--set", "sim.motion=0")
    camera = start(router_env, "camera_kinect", *still)
    segmenter = start(router_env, "segmenter", *still)
    try:
        with open_bus(bus_settings, "test-face", alive=False) as bus:
            inbox = bus.inbox("hair/mask")
            deadline, got = time.monotonic() + 120, None
            while got is None and time.monotonic() < deadline:
                got = inbox.get(timeout=1.0)
        assert got is not None, stop(segmenter)[-3000:]
        mask = got.message
    finally:
        stop(segmenter)
        stop(camera)
    world = build_world(SimSettings(view="front", motion=0.0))
    frame = world.render("front", 0.0)
    truth = face_truth(world.head, frame) & (frame.depth_mm > 0)
    face = mask.face.astype(bool)
    assert mask.face_ok and face.shape == truth.shape
    assert (face & truth).sum() > 0.95 * truth.sum(), "the region holds the face"
    assert face.sum() < 3 * truth.sum(), "and not the whole head"
