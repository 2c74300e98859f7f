"""The person shifts 3 cm in the seat mid-stroke: the real driver, on the simulated arm and person,
with the head tracked from rendered frames (studies/head_shift_study.py)."""

from __future__ import annotations

import pytest

from studies.head_shift_study import study


@pytest.fixture(scope="module")
def shifted() -> dict:
    return study(["medium-wavy"], ["left"], 6, [(0.0, 0.03, 0.0)], over_s=0.3, after_s=1.0, latency_s=0.07)


def test_a_3_cm_shift_mid_stroke_stops_it_soon_after_the_head_passes_the_set_distance(shifted):
    assert shifted["shifted_mid_stroke"] >= 2, shifted
    assert shifted["reacted"] == shifted["shifted_mid_stroke"]
    # Frames every 33 ms reach the driver 70 ms after they are taken.
    assert shifted["reacted_after_head_passed_head_moved_m_s_max"] < 0.15
    assert shifted["reacted_after_head_moved_all_the_way_s_max"] < 0.05


def test_after_the_shift_the_comb_stays_out_of_the_moved_heads_skull_and_the_force_stays_low(shifted):
    assert shifted["deepest_skull_intrusion_mm_max"] <= shifted["allowance_mm"]
    assert shifted["peak_force_after_shift_n_max"] < 5.0
    assert shifted["estimate_error_while_moving_mm_max"] < 10.0


def test_after_a_1_cm_shift_the_rest_of_each_stroke_follows_the_head_and_is_done():
    small = study(["medium-wavy"], ["left"], 6, [(0.012, 0.0, 0.0)], over_s=0.3, after_s=1.0, latency_s=0.07)
    assert small["shifted_mid_stroke"] >= 2 and small["done"] == small["followed_the_head"] == small["shifted_mid_stroke"], small
    assert small["deepest_skull_intrusion_mm_max"] <= small["allowance_mm"]
    assert small["peak_force_after_shift_n_max"] < 5.0
