"""Speed zone: the comb speed near the head, a faster limit across free space, in timing and validation."""

from __future__ import annotations

import numpy as np
import pytest

from common.jaco import model as jm
from common.jaco.limits import SafetyLimits, ViolationKind, validate
from common.jaco.speed_zone import SpeedZone
from common.jaco.timing import TimingSettings, time_trajectory

TOOL = jm.comb_tool()
LIMITS = jm.JointLimits()
COMB, TRANSIT = 0.05, 0.12
# HOME to a configuration beside the head (test_timing's long transit), the head where it ends.
TRANSIT_Q = np.array([jm.HOME_Q, np.radians([102.0, 242.0, 41.0, 319.0, -93.0, 96.0])])
END = jm.forward_kinematics(TRANSIT_Q[1], TOOL)[:3, 3]
HEAD_RADIUS = 0.09
CENTRE = END + np.array([0.0, 0.0, -(HEAD_RADIUS + 0.03)])  # the comb stops 3 cm above the head sphere
ZONE = SpeedZone(CENTRE, HEAD_RADIUS, TRANSIT)


def _limits(zone: SpeedZone | None) -> SafetyLimits:
    return SafetyLimits(workspace_min=np.full(3, -5.0), workspace_max=np.full(3, 5.0), comb_speed_m_s=COMB, speed_zone=zone)


def test_the_limit_is_the_comb_speed_near_the_head_and_ramps_to_the_transit_speed():
    out = np.array([1.0, 0.0, 0.0])
    gaps = np.array([0.0, 0.03, 0.06, 0.11, 0.16, 0.5])
    limit = ZONE.limit(CENTRE + (HEAD_RADIUS + gaps)[:, None] * out, COMB)
    np.testing.assert_allclose(limit, [COMB, COMB, COMB, (COMB + TRANSIT) / 2, TRANSIT, TRANSIT])
    assert ZONE.limit(CENTRE, COMB) == COMB  # inside the sphere too
    assert ZONE.limit(CENTRE + out, 0.14) == 0.14  # a comb speed above the transit speed holds everywhere
    with pytest.raises(ValueError):
        SpeedZone(CENTRE, HEAD_RADIUS, 0.0)
    with pytest.raises(ValueError, match="transit speed"):
        TimingSettings(speed_zone=SpeedZone(CENTRE, HEAD_RADIUS, 0.2))


def test_a_transit_is_faster_away_from_the_head_and_slow_near_it():
    slow = time_trajectory([TRANSIT_Q], TOOL, LIMITS, TimingSettings(comb_speed_m_s=COMB))
    zoned = time_trajectory([TRANSIT_Q], TOOL, LIMITS, TimingSettings(comb_speed_m_s=COMB, speed_zone=ZONE))
    assert zoned.duration < 0.75 * slow.duration  # 20.0 -> 12.8 s when written
    assert zoned.peak_comb_speed > 0.9 * TRANSIT
    tips = zoned.comb_poses[:, :3, 3]
    speed = np.linalg.norm(np.diff(tips, axis=0), axis=1) / 0.01
    allowed = ZONE.limit(tips, COMB)
    assert np.all(speed <= np.minimum(allowed[:-1], allowed[1:]) * (1 + 1e-6))
    near = np.linalg.norm(tips[1:] - CENTRE, axis=1) - HEAD_RADIUS < ZONE.slow_within_m
    assert near.any() and speed[near].max() <= COMB * (1 + 1e-6)
    assert validate(zoned.times, zoned.q, TOOL, _limits(ZONE)) == []


def test_the_validator_holds_a_fast_comb_near_the_head_to_the_comb_speed():
    zoned = time_trajectory([TRANSIT_Q], TOOL, LIMITS, TimingSettings(comb_speed_m_s=COMB, speed_zone=ZONE))
    # Without the zone (the comb speed everywhere) the same samples are too fast ...
    found = validate(zoned.times, zoned.q, TOOL, _limits(None))
    assert [v.kind for v in found] == [ViolationKind.COMB_SPEED]
    assert found[0].limit == COMB
    # ... and with the head moved to where the comb goes fast, so are they, against the comb speed there.
    tips = zoned.comb_poses[:, :3, 3]
    fastest = int(np.argmax(np.linalg.norm(np.diff(tips, axis=0), axis=1)))
    moved = SpeedZone(tips[fastest] + np.array([0.0, 0.0, -(HEAD_RADIUS + 0.02)]), HEAD_RADIUS, TRANSIT)
    found = validate(zoned.times, zoned.q, TOOL, _limits(moved))
    assert [v.kind for v in found] == [ViolationKind.COMB_SPEED]
    assert found[0].limit == pytest.approx(COMB)
