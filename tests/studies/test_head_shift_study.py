"""The person shifts 3 cm in the seat mid-stroke: the real driver, on the simulated arm and person,
with the head tracked from rendered frames (studies/head_shift_study.py)."""

from __future__ import annotations

import pytest

from studies.head_shift_study import study


@pytest.fixture(scope="module")
def jerked() -> dict:
    """3 cm in 0.3 s (up to 15 cm/s, 2 m/s^2): faster than the arm can move the comb out."""
    return study(["medium-wavy"], ["left"], 6, [(0.0, 0.03, 0.0)], over_s=0.3, after_s=1.0, latency_s=0.07)


@pytest.fixture(scope="module")
def shifted() -> dict:
    """3 cm over 1 s (up to 4.5 cm/s, 0.18 m/s^2), toward the left view's strokes and along them."""
    return study(["medium-wavy"], ["left"], 6, [(0.0, 0.03, 0.0), (0.03, 0.0, 0.0), (-0.03, 0.0, 0.0)], over_s=1.0,
                 after_s=1.0, latency_s=0.07)


def test_a_3_cm_jerk_mid_stroke_stops_it_soon_after_the_head_passes_the_set_distance(jerked):
    assert jerked["shifted_mid_stroke"] >= 2, jerked
    assert jerked["reacted"] == jerked["shifted_mid_stroke"]
    # Frames every 33 ms reach the driver 70 ms after they are taken.
    assert jerked["reacted_after_head_passed_head_moved_m_s_max"] < 0.15
    assert jerked["reacted_after_head_moved_all_the_way_s_max"] < 0.05
    assert jerked["estimate_error_while_moving_mm_max"] < 10.0


def test_after_a_jerk_into_the_comb_the_comb_is_out_soon_after_the_head_stops(jerked):
    # Where the head jerks into the comb's teeth it outruns the arm (the comb presses into it up to
    # 17 mm, at up to 39 N, in the simulator: services/arm_jaco/README.md); what the driver can
    # do is give way at once and keep going until the force is gone.
    assert all(r["outcome"] == "stopped" for r in jerked["every_run"] if r.get("shifted", True))
    assert (jerked["over_force_limit_after_moved_s_max"] or 0.0) < 0.3


def test_a_person_shifting_over_a_second_is_followed_and_never_pressed_past_the_force_limit(shifted):
    assert shifted["shifted_mid_stroke"] >= 6 and shifted["reacted"] == shifted["shifted_mid_stroke"], shifted
    assert shifted["peak_force_after_shift_n_max"] < 5.0
    # The planned strokes may run up to the skull keep-out's allowance; following a moving head
    # adds a little (6.4 mm at most when written; 8.7 mm at 6.1 N before the stroke looked ahead
    # to the head and followed it at 6 cm/s).
    assert shifted["deepest_skull_intrusion_mm_max"] <= shifted["allowance_mm"] + 4.0


def test_a_swaying_persons_strokes_follow_the_head_under_the_force_limit():
    # Looking ahead by the whole latency (0.08 s) made one of these strokes press 7.8 mm in, to a
    # force stop; at 0.04 s 2.6 mm, 1.9 N.
    swayed = study(["medium-wavy"], ["left"], 6, [(0.0, 0.0, 0.0)], over_s=0.3, after_s=1.0, latency_s=0.07)
    assert swayed["shifted_mid_stroke"] >= 2, swayed
    assert swayed["peak_force_after_shift_n_max"] < 4.0
    assert swayed["deepest_skull_intrusion_mm_max"] <= swayed["allowance_mm"] + 2.0


def test_after_a_1_cm_shift_the_rest_of_each_stroke_follows_the_head_and_is_done():
    small = study(["medium-wavy"], ["left"], 6, [(0.012, 0.0, 0.0)], over_s=0.3, after_s=1.0, latency_s=0.07)
    assert small["shifted_mid_stroke"] >= 2 and small["done"] == small["followed_the_head"] == small["shifted_mid_stroke"], small
    assert small["deepest_skull_intrusion_mm_max"] <= small["allowance_mm"]
    assert small["peak_force_after_shift_n_max"] < 5.0
