"""The processes of the system, one folder each; each folder's `main.py` has `Settings` and `run`.

Nothing in `common/` names a service's module: the launcher (`tools/launcher.py`) looks a
service up here and hands its main module to `common.runtime.serve`.
"""

from __future__ import annotations

import importlib
from types import ModuleType

from common.errors import ConfigError

SERVICES = ("camera_kinect", "segmenter", "planner", "trajectory", "arm_jaco", "ui_bridge")


def main_module(name: str) -> ModuleType:
    """`services.NAME.main`, imported now (only that service's own dependencies load)."""
    if name not in SERVICES:
        raise ConfigError(f"unknown service {name!r}; services: {', '.join(SERVICES)}")
    return importlib.import_module(f"services.{name}.main")
