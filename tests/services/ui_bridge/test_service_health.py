"""What a down service disables, named in plain words; STOP is never disabled."""

from services.ui_bridge.service_health import SERVICE_ROLES, health

ALL = set(SERVICE_ROLES)


def test_all_up_blocks_nothing():
    h = health(ALL)
    assert h.blocked == {"pick": "", "accept": ""} and h.stop_note == ""
    assert all(s["up"] for s in h.services)


def test_planner_down_blocks_picking_and_names_it():
    h = health(ALL - {"planner"})
    assert h.blocked["pick"] == "Picking a start point is off: path planning (planner) is not running."
    assert h.blocked["accept"] == ""
    assert [s["name"] for s in h.services if not s["up"]] == ["planner"]


def test_two_down_are_both_named():
    h = health(ALL - {"camera_kinect", "trajectory"})
    assert "the camera (camera_kinect) and the arm's motion preview (trajectory) are not running" in h.blocked["pick"]
    assert "trajectory" in h.blocked["accept"]


def test_arm_down_blocks_accept_and_explains_stop():
    h = health(ALL - {"arm_jaco"})
    assert "arm_jaco" in h.blocked["accept"] and h.blocked["pick"] == ""
    assert "arm_jaco" in h.stop_note
