"""ctypes binding of the Kinova SDK's USB command layer, `Kinova.API.USBCommandLayerUbuntu.so` (SDK 5.x).

Struct layouts follow KinovaTypes.h of the SDK 5.03 (COMMAND_LAYER_VERSION 50300, the one shipped
in kinova-ros's kinova_driver). Layout notes, checked against a C stub in the tests:
- AngularInfo holds 7 floats (Actuator1..Actuator7; the 7th is unused on the 6-joint JACO 2);
  older JACO SDKs (jaco-ros) had 6. Binding the wrong one shifts every field after it.
- C enums (POSITION_TYPE, HAND_MODE) are 4-byte ints with gcc on Linux (x86-64, aarch64).
- UserPosition {Type; Delay; CartesianInfo; AngularInfo; HandMode; FingersPosition} is 76 bytes and
  TrajectoryPoint {UserPosition; LimitationsActive; SynchroType; Limitation} 120.
- KinovaDevice {char SerialNumber[20]; char Model[20]; int VersionMajor, VersionMinor,
  VersionRelease, DeviceType, DeviceID} is 60 bytes.

Calling conventions: the header is C++ but its functions are `extern "C"`; its references
(`AngularPosition &Response`) are pointers in the ABI, and SetActiveDevice / SendBasicTrajectory
take their struct by value, as here. Functions return NO_ERROR_KINOVA (1) on success, except
GetDevices, which returns the number of devices and puts the error code in its second argument.
Units are the SDK's: degrees, degrees per second, newtons (N m for torques).
"""

from __future__ import annotations

import ctypes
from ctypes import POINTER, c_char, c_float, c_int

import numpy as np

from common.errors import HardwareUnavailable

NO_ERROR_KINOVA = 1
ANGULAR_VELOCITY = 8  # POSITION_TYPE
HAND_NOMOVEMENT = 0  # HAND_MODE
MAX_KINOVA_DEVICE = 20
SERIAL_LENGTH = 20


def _floats(*names: str) -> list[tuple[str, type]]:
    return [(name, c_float) for name in names]


class AngularInfo(ctypes.Structure):
    _fields_ = _floats(*(f"Actuator{i}" for i in range(1, 8)))


class FingersPosition(ctypes.Structure):
    _fields_ = _floats("Finger1", "Finger2", "Finger3")


class AngularPosition(ctypes.Structure):
    _fields_ = [("Actuators", AngularInfo), ("Fingers", FingersPosition)]


class CartesianInfo(ctypes.Structure):
    _fields_ = _floats("X", "Y", "Z", "ThetaX", "ThetaY", "ThetaZ")


class CartesianPosition(ctypes.Structure):
    _fields_ = [("Coordinates", CartesianInfo), ("Fingers", FingersPosition)]


class Limitation(ctypes.Structure):
    _fields_ = _floats("speedParameter1", "speedParameter2", "speedParameter3", "forceParameter1", "forceParameter2",
                       "forceParameter3", "accelerationParameter1", "accelerationParameter2", "accelerationParameter3")


class UserPosition(ctypes.Structure):
    _fields_ = [("Type", c_int), ("Delay", c_float), ("CartesianPosition", CartesianInfo), ("Actuators", AngularInfo),
                ("HandMode", c_int), ("Fingers", FingersPosition)]


class TrajectoryPoint(ctypes.Structure):
    _fields_ = [("Position", UserPosition), ("LimitationsActive", c_int), ("SynchroType", c_int), ("Limitations", Limitation)]


class KinovaDevice(ctypes.Structure):
    _fields_ = [("SerialNumber", c_char * SERIAL_LENGTH), ("Model", c_char * SERIAL_LENGTH), ("VersionMajor", c_int),
                ("VersionMinor", c_int), ("VersionRelease", c_int), ("DeviceType", c_int), ("DeviceID", c_int)]


DeviceList = KinovaDevice * MAX_KINOVA_DEVICE
_PROTOTYPES: dict[str, list[type]] = {
    "InitAPI": [], "CloseAPI": [], "MoveHome": [], "EraseAllTrajectories": [], "StartControlAPI": [], "StopControlAPI": [],
    "GetDevices": [DeviceList, POINTER(c_int)],
    "SetActiveDevice": [KinovaDevice],
    "GetAngularPosition": [POINTER(AngularPosition)],
    "GetAngularVelocity": [POINTER(AngularPosition)],
    "GetAngularForce": [POINTER(AngularPosition)],
    "GetCartesianForce": [POINTER(CartesianPosition)],
    "SendBasicTrajectory": [TrajectoryPoint],
}


def _joints(info: AngularInfo) -> np.ndarray:
    return np.array([info.Actuator1, info.Actuator2, info.Actuator3, info.Actuator4, info.Actuator5, info.Actuator6])


class KinovaSDK:
    """The SDK's functions this project uses, typed; every failure raises HardwareUnavailable."""

    def __init__(self, path: str) -> None:
        try:
            self._lib = ctypes.CDLL(path)
        except OSError as exc:
            raise HardwareUnavailable(
                f"cannot load the Kinova SDK from {path}: {exc}. If it cannot find its communication layer "
                "(Kinova.API.CommLayerUbuntu.so), start with LD_LIBRARY_PATH set to the SDK's folder") from None
        for name, argtypes in _PROTOTYPES.items():
            try:
                fn = getattr(self._lib, name)
            except AttributeError:
                raise HardwareUnavailable(f"{path} has no function {name}: is it Kinova.API.USBCommandLayerUbuntu.so of SDK 5.x?") from None
            fn.argtypes, fn.restype = argtypes, c_int

    def _call(self, name: str, *args: object) -> None:
        code = getattr(self._lib, name)(*args)
        if code != NO_ERROR_KINOVA:
            raise HardwareUnavailable(f"Kinova SDK {name} failed with error {code} (codes: Kinova.API.USBCommandLayerUbuntu.h)")

    def init_api(self) -> None:
        self._call("InitAPI")

    def close_api(self) -> None:
        self._call("CloseAPI")

    def devices(self) -> list[KinovaDevice]:
        found, code = DeviceList(), c_int(0)
        count = self._lib.GetDevices(found, ctypes.byref(code))
        if code.value != NO_ERROR_KINOVA:
            raise HardwareUnavailable(f"Kinova SDK GetDevices failed with error {code.value}")
        return [found[i] for i in range(max(0, min(count, MAX_KINOVA_DEVICE)))]

    def set_active_device(self, device: KinovaDevice) -> None:
        self._call("SetActiveDevice", device)

    def move_home(self) -> None:
        self._call("MoveHome")

    def start_control(self) -> None:
        self._call("StartControlAPI")

    def stop_control(self) -> None:
        self._call("StopControlAPI")

    def erase_all_trajectories(self) -> None:
        self._call("EraseAllTrajectories")

    def _angular(self, name: str) -> np.ndarray:
        out = AngularPosition()
        self._call(name, ctypes.byref(out))
        return _joints(out.Actuators)

    def angular_position(self) -> np.ndarray:
        """Joint angles (6,), degrees."""
        return self._angular("GetAngularPosition")

    def angular_velocity(self) -> np.ndarray:
        """Joint velocities (6,), degrees per second."""
        return self._angular("GetAngularVelocity")

    def angular_force(self) -> np.ndarray:
        """Joint torques (6,), N m."""
        return self._angular("GetAngularForce")

    def cartesian_force(self) -> np.ndarray:
        """The SDK's estimate of the force (N) and moment (N m) at the end effector: (fx, fy, fz, mx, my, mz)."""
        out = CartesianPosition()
        self._call("GetCartesianForce", ctypes.byref(out))
        c = out.Coordinates
        return np.array([c.X, c.Y, c.Z, c.ThetaX, c.ThetaY, c.ThetaZ])

    def send_angular_velocity(self, deg_per_s: np.ndarray) -> None:
        """One angular velocity command (6,) in degrees per second; the arm expects one every 10 ms."""
        point = TrajectoryPoint()  # ctypes zero-fills: no limitations, no synchro, fingers still
        point.Position.Type, point.Position.HandMode = ANGULAR_VELOCITY, HAND_NOMOVEMENT
        a = point.Position.Actuators
        a.Actuator1, a.Actuator2, a.Actuator3, a.Actuator4, a.Actuator5, a.Actuator6 = (float(v) for v in deg_per_s)
        self._call("SendBasicTrajectory", point)
