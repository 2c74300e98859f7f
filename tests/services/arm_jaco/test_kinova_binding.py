"""The Kinova SDK binding against a C stub with the SDK's function names and struct layouts
(tests/mocks/kinova_sdk_stub.c, compiled by gcc into tmp_path): a layout mistake on the Python side
(a missing Actuator7, an enum of the wrong size) shows up as wrong sizes or shifted values.
"""

from __future__ import annotations

import ctypes

import numpy as np
import pytest

from common.errors import HardwareUnavailable
from services.arm_jaco import kinova_sdk as k
from services.arm_jaco.jaco_arm import JacoArm
from tests.mocks.gcc import compile_shared_library
from tests.mocks.kinova_stub import CALL, build_kinova_stub


@pytest.fixture
def stub(tmp_path):
    library = build_kinova_stub(tmp_path)
    lib = ctypes.CDLL(str(library))
    lib.stub_set_force_z.argtypes = [ctypes.c_float]
    return library, lib


def test_struct_layouts_match_the_header(stub):
    _, lib = stub
    ours = [k.AngularInfo, k.AngularPosition, k.CartesianPosition, k.Limitation, k.UserPosition, k.TrajectoryPoint, k.KinovaDevice]
    assert [ctypes.sizeof(t) for t in ours] == [lib.stub_sizeof(i) for i in range(len(ours))]
    assert [ctypes.sizeof(t) for t in ours] == [28, 40, 36, 36, 76, 120, 60], "the SDK 5.x sizes documented in kinova_sdk.py"


def test_readings_are_the_sdk_values_in_degrees_and_newtons(stub):
    library, lib = stub
    sdk = k.KinovaSDK(str(library))
    assert np.allclose(sdk.angular_position(), 10.0 + 45.0 * np.arange(6)), "Actuator7 is dropped, not shifted in"
    assert np.allclose(sdk.angular_velocity(), 1.0 + np.arange(6))
    assert np.allclose(sdk.angular_force(), 0.5 + 0.5 * np.arange(6))
    assert np.allclose(sdk.cartesian_force(), [0.5, -1.0, 2.0, 0.1, 0.2, 0.3])
    lib.stub_set_devices(2)
    first, second = sdk.devices()
    assert (first.SerialNumber, second.SerialNumber, first.DeviceID) == (b"PJ00000001", b"PJ00000002", 40)
    sdk.move_home()
    assert lib.stub_calls(CALL["MoveHome"]) == 1


def test_the_jaco_backend_connects_reads_radians_and_streams_velocities_in_degrees(stub):
    library, lib = stub
    lib.stub_set_devices(2)
    arm = JacoArm(str(library), serial="PJ00000002", position_gain=2.0)
    active = k.KinovaDevice()
    lib.stub_active(ctypes.byref(active))
    assert active.SerialNumber == b"PJ00000002" and active.DeviceID == 41, "the device struct went by value, intact"
    assert [lib.stub_calls(CALL[n]) for n in ("InitAPI", "StartControlAPI", "EraseAllTrajectories")] == [1, 1, 1]
    reading = arm.read()
    assert np.allclose(reading.q, np.radians(10.0 + 45.0 * np.arange(6)))
    assert np.allclose(reading.dq, np.radians(1.0 + np.arange(6)))
    arm.start_stroke()  # tares the force at rest: 0.5, -1, 2 N
    lib.stub_set_force_z(5.0)
    assert arm.read().force_n == pytest.approx(3.0)
    # Track the reading plus 0.01 rad on joint 1 while moving at 0.1 rad/s on joint 2; joint 4 is
    # asked for a whole turn plus 0.02 rad: continuous, so it corrects only the 0.02 rad.
    target = reading.q + np.array([0.01, 0.0, 0.0, 2 * np.pi + 0.02, 0.0, 0.0])
    arm.command(target, np.array([0.0, 0.1, 0.0, 0.0, 0.0, 0.0]))
    point = k.TrajectoryPoint()
    lib.stub_last_point(ctypes.byref(point))
    assert point.Position.Type == k.ANGULAR_VELOCITY and point.Position.HandMode == k.HAND_NOMOVEMENT
    a = point.Position.Actuators
    sent = np.array([a.Actuator1, a.Actuator2, a.Actuator3, a.Actuator4, a.Actuator5, a.Actuator6, a.Actuator7])
    assert np.allclose(sent, np.degrees([0.02, 0.1, 0.0, 0.04, 0.0, 0.0, 0.0]), atol=1e-4)
    assert point.LimitationsActive == 0
    arm.command(reading.q + 0.5, np.zeros(6))
    lib.stub_last_point(ctypes.byref(point))
    assert point.Position.Actuators.Actuator1 == pytest.approx(36.0, abs=1e-3), "clamped to joint 1's 36 deg/s"
    arm.close()
    lib.stub_last_point(ctypes.byref(point))
    assert point.Position.Actuators.Actuator2 == 0.0, "closing leaves the arm commanded to rest"
    assert [lib.stub_calls(CALL[n]) for n in ("StopControlAPI", "CloseAPI")] == [1, 1]


def test_missing_sdk_or_arm_and_sdk_errors_are_clear(stub, tmp_path):
    library, lib = stub
    with pytest.raises(HardwareUnavailable, match="jaco_sdk_path"):
        JacoArm("")
    with pytest.raises(HardwareUnavailable, match="does not exist.*jaco_sdk_path"):
        JacoArm(str(tmp_path / "nowhere.so"))
    lib.stub_set_devices(0)
    with pytest.raises(HardwareUnavailable, match="no JACO on USB"):
        JacoArm(str(library))
    sdk = k.KinovaSDK(str(library))
    sdk.stop_control()
    with pytest.raises(HardwareUnavailable, match="StopControlAPI failed with error 1033"):
        sdk.stop_control()
    not_sdk = tmp_path / "libother.so"
    (tmp_path / "other.c").write_text("int Something(void) { return 1; }")
    compile_shared_library(tmp_path / "other.c", not_sdk)
    with pytest.raises(HardwareUnavailable, match="has no function InitAPI"):
        k.KinovaSDK(str(not_sdk))
