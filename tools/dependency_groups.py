"""What each process needs installed: pyproject.toml's optional dependency groups, read back from
the installed package's metadata, so the groups have one home.

`hairbot run NAME` refuses to start a service whose group is not installed, naming the command
that installs it; `hairbot up` (every process on this machine) installs the missing part of the
group "all" itself, so that `pip install -e . && hairbot up` runs the whole system.
"""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from importlib import metadata

from common.errors import ConfigError

DISTRIBUTION = "hairbot"
# The group each service's process installs (pyproject.toml, [project.optional-dependencies]).
SERVICE_GROUPS = {"camera_kinect": "camera", "segmenter": "segmenter", "planner": "planner",
                  "trajectory": "trajectory", "arm_jaco": "arm", "ui_bridge": "ui"}
# Import names where they differ from the distribution's name.
_MODULES = {"opencv-python-headless": "cv2", "eclipse-zenoh": "zenoh", "rerun-sdk": "rerun",
            "pytorch-kinematics": "pytorch_kinematics", "scikit-image": "skimage", "pyyaml": "yaml"}
_NAME = re.compile(r"^\s*([A-Za-z0-9][A-Za-z0-9._-]*)(\[[^\]]*\])?")
_EXTRA = re.compile(r"""extra\s*==\s*["']([^"']+)["']""")


def group_requirements(group: str, requires: list[str] | None = None) -> list[str]:
    """The requirement strings of `group` (e.g. "ruckig>=0.19"), its nested groups expanded."""
    requires = (metadata.requires(DISTRIBUTION) or []) if requires is None else requires
    by_group: dict[str, list[str]] = {}
    for line in requires:
        spec, _, marker = line.partition(";")
        extra = _EXTRA.search(marker)
        if extra:
            by_group.setdefault(extra.group(1), []).append(spec.strip())
    if group not in by_group:
        raise ConfigError(f"no dependency group {group!r}; groups: {', '.join(sorted(by_group))}")
    out: list[str] = []
    pending, seen = [group], set()
    while pending:
        name = pending.pop(0)
        if name in seen:
            continue
        seen.add(name)
        for spec in by_group.get(name, []):
            match = _NAME.match(spec)
            if match and match.group(1).lower() == DISTRIBUTION and match.group(2):
                pending += [g.strip() for g in match.group(2).strip("[]").split(",")]
            elif spec not in out:
                out.append(spec)
    return out


def module_of(requirement: str) -> str:
    """The import name a requirement provides ("opencv-python-headless>=4.9" -> "cv2")."""
    match = _NAME.match(requirement)
    if not match:
        raise ValueError(f"not a requirement: {requirement!r}")
    name = match.group(1).lower()
    return _MODULES.get(name, name.replace("-", "_"))


def missing(requirements: list[str]) -> list[str]:
    """The requirements whose module cannot be imported here (versions are pip's business)."""
    return [r for r in requirements if importlib.util.find_spec(module_of(r)) is None]


def install_command(group: str) -> str:
    return f"pip install '{DISTRIBUTION}[{group}]'  (from a checkout: pip install -e '.[{group}]')"


def check_service(name: str) -> None:
    """Raise ConfigError, naming the install command, if service `name`'s group is not installed."""
    group = SERVICE_GROUPS[name]
    absent = missing(group_requirements(group))
    if absent:
        raise ConfigError(f"{name} needs {', '.join(absent)}, not installed on this machine: {install_command(group)}")


def install_missing(group: str = "all") -> None:
    """pip-install what `group` needs and this interpreter lacks; nothing when all is there."""
    absent = missing(group_requirements(group))
    if not absent:
        return
    print(f"hairbot: installing what the processes need ({', '.join(absent)}): pip install {' '.join(absent)}", flush=True)
    done = subprocess.run([sys.executable, "-m", "pip", "install", *absent])
    if done.returncode != 0:
        raise ConfigError(f"pip could not install {', '.join(absent)}; install them by hand: {install_command(group)}")
