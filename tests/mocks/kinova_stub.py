"""The Kinova SDK's shared library, played by a C stub (kinova_sdk_stub.c): the SDK's function names
and struct layouts, calls counted, canned angles returned. No JACO, no SDK install needed."""

from __future__ import annotations

from pathlib import Path

from tests.mocks.gcc import compile_shared_library

SOURCE = Path(__file__).with_name("kinova_sdk_stub.c")
LIBRARY_NAME = "Kinova.API.USBCommandLayerUbuntu.so"  # the SDK's own file name
# Index of each SDK function's call counter, for the stub's stub_calls(index) (its enum C_INIT ...).
CALL = {name: i for i, name in enumerate(
    ["InitAPI", "CloseAPI", "GetDevices", "SetActiveDevice", "MoveHome", "GetAngularPosition", "GetAngularVelocity",
     "GetAngularForce", "GetCartesianForce", "SendBasicTrajectory", "EraseAllTrajectories", "StartControlAPI", "StopControlAPI"])}


def build_kinova_stub(directory: Path) -> Path:
    """Compile the stub into `directory`; the .so's path (what arm_jaco.jaco_sdk_path takes).
    Skips the calling test where gcc is missing."""
    return compile_shared_library(SOURCE, Path(directory) / LIBRARY_NAME, "-O1")
