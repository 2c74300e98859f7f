"""The Kinova SDK binding against a C stub with the SDK's function names and struct layouts.

The stub is compiled by the test (gcc) into tmp_path. Its structs are transcribed from KinovaTypes.h
of the SDK 5.03 in C syntax, so a layout mistake on the Python side (a missing Actuator7, an enum of
the wrong size) shows up as wrong sizes or shifted values. It records calls and returns canned angles.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess

import numpy as np
import pytest

from common.errors import HardwareUnavailable
from services.arm_jaco import kinova_sdk as k
from services.arm_jaco.jaco_arm import JacoArm

STUB_C = r"""
#include <string.h>
enum POSITION_TYPE { NOMOVEMENT_POSITION = 0, ANGULAR_VELOCITY = 8 };
enum HAND_MODE { HAND_NOMOVEMENT, POSITION_MODE };
struct AngularInfo { float Actuator1, Actuator2, Actuator3, Actuator4, Actuator5, Actuator6, Actuator7; };
struct FingersPosition { float Finger1, Finger2, Finger3; };
struct AngularPosition { struct AngularInfo Actuators; struct FingersPosition Fingers; };
struct CartesianInfo { float X, Y, Z, ThetaX, ThetaY, ThetaZ; };
struct CartesianPosition { struct CartesianInfo Coordinates; struct FingersPosition Fingers; };
struct Limitation { float speedParameter1, speedParameter2, speedParameter3, forceParameter1, forceParameter2,
                    forceParameter3, accelerationParameter1, accelerationParameter2, accelerationParameter3; };
struct UserPosition { enum POSITION_TYPE Type; float Delay; struct CartesianInfo CartesianPosition;
                      struct AngularInfo Actuators; enum HAND_MODE HandMode; struct FingersPosition Fingers; };
struct TrajectoryPoint { struct UserPosition Position; int LimitationsActive; int SynchroType; struct Limitation Limitations; };
struct KinovaDevice { char SerialNumber[20]; char Model[20]; int VersionMajor, VersionMinor, VersionRelease, DeviceType, DeviceID; };

static int calls[16];
static int n_devices = 1;
static float force_z = 2.0f;
static struct TrajectoryPoint last_point;
static struct KinovaDevice active;
enum { C_INIT, C_CLOSE, C_DEVICES, C_ACTIVE, C_HOME, C_POS, C_VEL, C_TORQUE, C_FORCE, C_SEND, C_ERASE, C_START, C_STOP };

int InitAPI(void) { calls[C_INIT]++; return 1; }
int CloseAPI(void) { calls[C_CLOSE]++; return 1; }
int GetDevices(struct KinovaDevice devices[20], int *result) {
    calls[C_DEVICES]++;
    for (int i = 0; i < n_devices; i++) {
        memset(&devices[i], 0, sizeof devices[i]);
        strcpy(devices[i].SerialNumber, i == 0 ? "PJ00000001" : "PJ00000002");
        strcpy(devices[i].Model, "JACO2");
        devices[i].VersionMajor = 6; devices[i].DeviceType = 3; devices[i].DeviceID = 40 + i;
    }
    *result = 1;
    return n_devices;
}
int SetActiveDevice(struct KinovaDevice device) { calls[C_ACTIVE]++; active = device; return 1; }
int MoveHome(void) { calls[C_HOME]++; return 1; }
static void fill(struct AngularPosition *r, float a, float step) {
    float *v = &r->Actuators.Actuator1;
    for (int i = 0; i < 7; i++) v[i] = a + step * i;
    r->Fingers.Finger1 = -1; r->Fingers.Finger2 = -2; r->Fingers.Finger3 = -3;
}
int GetAngularPosition(struct AngularPosition *r) { calls[C_POS]++; fill(r, 10.0f, 45.0f); return 1; }
int GetAngularVelocity(struct AngularPosition *r) { calls[C_VEL]++; fill(r, 1.0f, 1.0f); return 1; }
int GetAngularForce(struct AngularPosition *r) { calls[C_TORQUE]++; fill(r, 0.5f, 0.5f); return 1; }
int GetCartesianForce(struct CartesianPosition *r) {
    calls[C_FORCE]++;
    r->Coordinates.X = 0.5f; r->Coordinates.Y = -1.0f; r->Coordinates.Z = force_z;
    r->Coordinates.ThetaX = 0.1f; r->Coordinates.ThetaY = 0.2f; r->Coordinates.ThetaZ = 0.3f;
    return 1;
}
int SendBasicTrajectory(struct TrajectoryPoint point) { calls[C_SEND]++; last_point = point; return 1; }
int EraseAllTrajectories(void) { calls[C_ERASE]++; return 1; }
int StartControlAPI(void) { calls[C_START]++; return 1; }
int StopControlAPI(void) { calls[C_STOP]++; return calls[C_STOP] > 1 ? 1033 : 1; }

int stub_calls(int which) { return calls[which]; }
void stub_last_point(struct TrajectoryPoint *out) { *out = last_point; }
void stub_active(struct KinovaDevice *out) { *out = active; }
void stub_set_devices(int n) { n_devices = n; }
void stub_set_force_z(float z) { force_z = z; }
int stub_sizeof(int which) {
    switch (which) {
        case 0: return sizeof(struct AngularInfo); case 1: return sizeof(struct AngularPosition);
        case 2: return sizeof(struct CartesianPosition); case 3: return sizeof(struct Limitation);
        case 4: return sizeof(struct UserPosition); case 5: return sizeof(struct TrajectoryPoint);
        default: return sizeof(struct KinovaDevice);
    }
}
"""
CALL = {name: i for i, name in enumerate(
    ["InitAPI", "CloseAPI", "GetDevices", "SetActiveDevice", "MoveHome", "GetAngularPosition", "GetAngularVelocity",
     "GetAngularForce", "GetCartesianForce", "SendBasicTrajectory", "EraseAllTrajectories", "StartControlAPI", "StopControlAPI"])}


@pytest.fixture
def stub(tmp_path):
    if shutil.which("gcc") is None:
        pytest.skip("gcc is needed to build the SDK stub")
    source, library = tmp_path / "kinova_stub.c", tmp_path / "Kinova.API.USBCommandLayerUbuntu.so"
    source.write_text(STUB_C)
    subprocess.run(["gcc", "-shared", "-fPIC", "-O1", "-o", str(library), str(source)], check=True, capture_output=True)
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
    subprocess.run(["gcc", "-shared", "-fPIC", "-o", str(not_sdk), str(tmp_path / "other.c")], check=True)
    with pytest.raises(HardwareUnavailable, match="has no function InitAPI"):
        k.KinovaSDK(str(not_sdk))
