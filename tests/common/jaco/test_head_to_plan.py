"""[safety] follow_head: which head the planner and the driver place the keep-outs around."""

from __future__ import annotations

import numpy as np

from common.jaco.safety_settings import SafetySettings
from common.messages import HeadEstimate

CONFIGURED = SafetySettings().head_centre


def estimate(offset_m=(0.0, 0.0, 0.0), ok: bool = True, reason: str = "") -> HeadEstimate:
    return HeadEstimate(frame_stamp_ns=1, frame_seq=1, ok=ok, centre_m=CONFIGURED + np.asarray(offset_m), motion=np.eye(4),
                        matched=500, rms_m=0.002, reason=reason)


def test_without_follow_head_the_configured_head_is_used_whatever_the_estimate():
    centre, why = SafetySettings().head_to_plan(estimate((0.05, 0, 0)), 0.0)
    assert np.allclose(centre, CONFIGURED) and why == ""


def test_with_follow_head_a_fresh_estimate_within_the_bounds_places_the_head():
    safety = SafetySettings(follow_head=True, head_bounds_m=0.1)
    centre, why = safety.head_to_plan(estimate((0.06, -0.02, 0.0)), 0.1)
    assert np.allclose(centre, CONFIGURED + [0.06, -0.02, 0.0]) and why == ""


def test_with_follow_head_no_stale_unseen_or_displaced_head_is_planned_around():
    safety = SafetySettings(follow_head=True, head_bounds_m=0.1, head_estimate_max_age_s=0.5)
    for found, age, words in [(None, 0.0, "no recent head estimate"), (estimate(), 0.6, "no recent head estimate"),
                              (estimate(ok=False, reason="too little hair"), 0.0, "not seen well enough: too little hair"),
                              (estimate((0.12, 0.0, 0.0)), 0.0, "the person is not where the arm was set up for")]:
        centre, why = safety.head_to_plan(found, age)
        assert centre is None and words in why, why


def test_the_keep_outs_move_with_the_head_and_the_workspace_box_stays_where_the_arm_was_set_up():
    safety = SafetySettings()
    moved = CONFIGURED + [0.06, 0.0, -0.03]
    here, there = safety.limits(0.05), safety.limits(0.05, moved)
    assert np.allclose(there.head.centre - here.head.centre, [0.06, 0.0, -0.03])
    assert np.allclose(there.skull.centre - here.skull.centre, [0.06, 0.0, -0.03])
    assert np.array_equal(there.workspace_min, here.workspace_min) and np.array_equal(there.workspace_max, here.workspace_max)
    assert np.allclose(there.speed_zone.centre - here.speed_zone.centre, [0.06, 0.0, -0.03])
    probe = np.array([[moved[0], moved[1], moved[2] - 0.25]])  # below the moved head: its chest
    assert there.body.intrusion_xyz(*probe.T[:, :, None]).max() > here.body.intrusion_xyz(*probe.T[:, :, None]).max()
