"""No stroke starts on the face or goes onto it, whatever the hair mask says (hair/mask's face region)."""

from __future__ import annotations

import numpy as np
import pytest

from services.planner.frame_planner import FACE_STOP, FramePlanner
from services.planner.plan_result import PlanError


@pytest.fixture(scope="module")
def scene(wavy_hair):
    """Synthetic hair flowing down over the whole image, a mask that takes all of it for hair, and
    a face region across its middle (rows 200-299): the network's mistake on real photographs."""
    rgb = np.repeat(wavy_hair.grey[:, :, None], 3, axis=2)
    mask = np.zeros(rgb.shape[:2], np.uint8)
    mask[20:460, 100:540] = 1
    face = np.zeros_like(mask)
    face[200:300, 100:540] = 1
    return rgb, mask, face


@pytest.mark.parametrize("method", ["image", "straight"])
def test_a_stroke_down_the_hair_ends_before_the_face(scene, method):
    rgb, mask, face = scene
    free = FramePlanner(rgb, mask, max_stroke_m=None).plan((320.0, 60.0), method)
    assert free.points[:, 1].max() > 300, "the premise: without the face region the stroke runs through it"
    stopped = FramePlanner(rgb, mask, max_stroke_m=None, face=face).plan((320.0, 60.0), method)
    assert stopped.stop_reason == FACE_STOP
    assert stopped.points[:, 1].max() < 200 and len(stopped.points) >= 2
    assert np.array_equal(stopped.points, free.points[: len(stopped.points)]), "the same path, cut"


def test_a_start_on_the_face_is_refused_with_what_to_do(scene):
    rgb, mask, face = scene
    planner = FramePlanner(rgb, mask, max_stroke_m=None, face=face)
    with pytest.raises(PlanError) as refused:
        planner.plan((320.0, 250.0))
    assert refused.value.reason == "start_on_face" and "pick one on the hair, away from the face" in str(refused.value)
    below = planner.plan((320.0, 320.0))
    assert below.points[:, 1].min() >= 300, "below the face the hair is combed as before"
    assert FramePlanner(rgb, mask, max_stroke_m=None, face=np.zeros_like(face)).plan((320.0, 250.0)).points.size
