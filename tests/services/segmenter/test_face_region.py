"""The face region on simulated frames, judged against the simulator's own face (sim_world/face_truth.py)."""

from __future__ import annotations

import numpy as np
import pytest

from common.jaco.limits import FaceKeepOut
from common.jaco.safety_settings import SafetySettings
from services.segmenter.face_region import face_region
from sim_world.face_truth import face_truth
from sim_world.head import HeadParams
from sim_world.style import HairStyle
from sim_world.world import World

CONFIGURED = FaceKeepOut.of_head(SafetySettings().head_centre)


@pytest.fixture(scope="module")
def frames():
    out = []
    for style in ("medium-straight", "short-curly"):
        world = World(HairStyle.parse(style, color="brown", density=0.5), seed=3, randomize="none", motion=0.0)
        for view in ("front", "left"):
            frame = world.render(view)
            out.append((f"{style} {view}", frame, face_truth(world.head, frame)))
    return out


def _covered(region: np.ndarray, truth: np.ndarray, frame) -> float:
    """The share of the true face's pixels with Kinect depth that the region holds."""
    seen = truth & (frame.depth_mm > 0)
    return float((region & seen).sum() / max(seen.sum(), 1))


def test_the_region_holds_the_true_face_in_every_view(frames):
    for name, frame, truth in frames:
        region = face_region(frame.depth_mm, frame.K, frame.T_base_cam, CONFIGURED, frame.hair_mask)
        assert _covered(region, truth, frame) > 0.97, name
        assert region.sum() < 3 * max(truth.sum(), 3000), f"{name}: the face and the hair beside it, not the whole head"


def test_a_hair_mask_that_takes_the_face_for_hair_does_not_hide_it(frames):
    """The network of real photographs marks faces as hair: the keep-out's part of the region
    does not ask the mask."""
    for name, frame, truth in frames:
        if "front" not in name:
            continue
        everything = np.ones_like(frame.hair_mask)
        region = face_region(frame.depth_mm, frame.K, frame.T_base_cam, CONFIGURED, everything)
        assert _covered(region, truth, frame) > 0.9, name


def test_the_region_is_where_the_head_is_and_needs_depth():
    moved = np.array(SafetySettings().head_centre) + [0.0, 0.0, 0.08]  # sitting higher
    world = World(HairStyle.parse("short-curly", color="brown", density=0.5), seed=3, randomize="none", motion=0.0,
                  head=HeadParams(centre_m=tuple(moved)))
    frame = world.render("front")
    truth = face_truth(world.head, frame)
    where_it_is = face_region(frame.depth_mm, frame.K, frame.T_base_cam, FaceKeepOut.of_head(moved), frame.hair_mask)
    where_configured = face_region(frame.depth_mm, frame.K, frame.T_base_cam, CONFIGURED, frame.hair_mask)
    assert _covered(where_it_is, truth, frame) > 0.97
    assert _covered(where_configured, truth, frame) < 0.6, "8 cm off, the configured head misses much of the face"
    no_depth = np.zeros_like(frame.depth_mm)
    assert not face_region(no_depth, frame.K, frame.T_base_cam, FaceKeepOut.of_head(moved), frame.hair_mask).any()
