"""The Kinect, played by Debian's fakenect: libfreenect built to replay a dump folder (written by
tools.fakenect_dump) instead of reading a USB device. Only where libfreenect (fakenect) is installed."""

from __future__ import annotations

import glob
from pathlib import Path

from tests.mocks.gcc import compile_shared_library

FAKENECT_DIR = next(iter(glob.glob("/usr/lib/*/fakenect")), None)  # None: not installed (.ci/run installs it)
SHIM_SOURCE = Path(__file__).with_name("freenect_camera_to_world_shim.c")


def fakenect_env(env: dict, dump: Path, directory: Path) -> dict:
    """`env` for a process whose libfreenect replays `dump`: fakenect first on the library path, and
    the one-function shim (freenect_camera_to_world_shim.c, built into `directory`) preloaded."""
    shim = compile_shared_library(SHIM_SOURCE, Path(directory) / "libcamera_to_world_shim.so")
    return dict(env, LD_LIBRARY_PATH=FAKENECT_DIR, LD_PRELOAD=str(shim), FAKENECT_PATH=str(dump))
