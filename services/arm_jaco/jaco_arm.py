"""The real JACO 2 (j2n6s300) through the Kinova SDK (`kinova_sdk.py`), streaming joint velocities.

Connect: InitAPI, the arm whose serial is configured (or the first found), StartControlAPI,
EraseAllTrajectories (nothing left over from another program runs). Each control cycle:
GetAngularPosition / GetAngularVelocity / GetCartesianForce, then one SendBasicTrajectory in
angular velocity mode (degrees per second, the SDK's usual way to stream at 100 Hz): the
trajectory's velocity plus `position_gain` times the tracking error (continuous joints wrapped to
the shortest way), clamped to the joint velocity limits. The SDK's angles are the bus's angles in
degrees (the Kinova SDK convention), so converting is only degrees <-> radians.

Force: the magnitude of the SDK's Cartesian force estimate (from the joint torques) minus its value
at rest when the run started (`start_stroke`). The estimate includes model errors that change with
the arm's pose, so on a long transit the baseline drifts; a wrist force sensor would do better.
Not yet run against a real arm: the binding is tested against a C stub with the SDK's names and
layouts (tests/services/arm_jaco/test_kinova_binding.py).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from common.errors import HardwareUnavailable
from common.jaco import model as jm
from services.arm_jaco.backend import ArmBackend, JointReading
from services.arm_jaco.kinova_sdk import KinovaSDK

SDK_HINT = ("set [arm_jaco] jaco_sdk_path to Kinova.API.USBCommandLayerUbuntu.so of the Kinova SDK 5.x "
            "(kinova-ros ships it in kinova_driver/lib/<arch>)")


class JacoArm(ArmBackend):
    name = "jaco"

    def __init__(self, sdk_path: str, *, serial: str = "", position_gain: float = 2.0, dt: float = 0.01,
                 joints: jm.JointLimits | None = None) -> None:
        if not sdk_path:
            raise HardwareUnavailable(f"the jaco backend needs the Kinova SDK: {SDK_HINT}")
        if not Path(sdk_path).is_file():
            raise HardwareUnavailable(f"the Kinova SDK {sdk_path} does not exist: {SDK_HINT}")
        self.position_gain, self.dt = position_gain, dt
        self.joints = joints or jm.JointLimits()
        self.sdk = KinovaSDK(sdk_path)
        self.sdk.init_api()
        devices = self.sdk.devices()
        chosen = [d for d in devices if not serial or d.SerialNumber.decode(errors="replace") == serial]
        if not chosen:
            seen = ", ".join(d.SerialNumber.decode(errors="replace") for d in devices) or "none"
            self.sdk.close_api()
            raise HardwareUnavailable(f"no JACO {'with serial ' + serial + ' ' if serial else ''}on USB (found: {seen}): "
                                      "is it powered and plugged in, and may this user open it (udev rules)?")
        self.sdk.set_active_device(chosen[0])
        self.sdk.start_control()
        self.sdk.erase_all_trajectories()
        self._force_bias = np.zeros(3)
        self._q = np.radians(self.sdk.angular_position())

    def read(self) -> JointReading:
        self._q = np.radians(self.sdk.angular_position())
        dq = np.radians(self.sdk.angular_velocity())
        force = self.sdk.cartesian_force()[:3] - self._force_bias
        return JointReading(self._q.copy(), dq, float(np.linalg.norm(force)))

    def command(self, q: np.ndarray, dq: np.ndarray) -> None:
        error = np.asarray(q, dtype=np.float64) - self._q  # against the latest reading: no extra USB call
        continuous = ~self.joints.bounded
        error[continuous] = (error[continuous] + np.pi) % (2 * np.pi) - np.pi
        v = np.clip(np.asarray(dq, dtype=np.float64) + self.position_gain * error, -self.joints.velocity, self.joints.velocity)
        self.sdk.send_angular_velocity(np.degrees(v))

    def start_stroke(self) -> None:
        self._force_bias = self.sdk.cartesian_force()[:3]

    def close(self) -> None:
        try:
            self.sdk.send_angular_velocity(np.zeros(jm.N_JOINTS))
            self.sdk.erase_all_trajectories()
            self.sdk.stop_control()
        finally:
            self.sdk.close_api()
