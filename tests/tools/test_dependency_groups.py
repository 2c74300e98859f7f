"""The dependency groups as the installed package's metadata states them, and the checks that
`hairbot run` and `hairbot up` make with them."""

from __future__ import annotations

import pytest

from common.errors import ConfigError
from services import SERVICES
from tools import dependency_groups as dg

REQUIRES = [
    "numpy>=1.26",
    'ruckig>=0.19; extra == "arm"',
    'opencv-python-headless>=4.9; extra == "sim"',
    'hairbot[arm,sim]; extra == "all"',
    'aiohttp>=3.9; extra == "all"',
]


def test_nested_groups_expand_to_their_requirements_once():
    assert dg.group_requirements("arm", REQUIRES) == ["ruckig>=0.19"]
    assert sorted(dg.group_requirements("all", REQUIRES)) == ["aiohttp>=3.9", "opencv-python-headless>=4.9", "ruckig>=0.19"]


def test_an_unknown_group_names_the_groups_there_are():
    with pytest.raises(ConfigError, match="groups: all, arm, sim"):
        dg.group_requirements("gpu", REQUIRES)


def test_import_names_of_requirements():
    assert dg.module_of("opencv-python-headless>=4.9") == "cv2"
    assert dg.module_of("eclipse-zenoh>=1.10,<2") == "zenoh"
    assert dg.module_of("pytest-timeout>=2.3") == "pytest_timeout"
    assert dg.missing(["numpy>=1.26", "surely-not-installed-here>=1"]) == ["surely-not-installed-here>=1"]


def test_the_installed_groups_cover_every_service_and_only_the_segmenter_needs_torch():
    everything = dg.group_requirements("all")
    for name in SERVICES:
        needs = dg.group_requirements(dg.SERVICE_GROUPS[name])
        assert set(needs) <= set(everything), name
        assert any(r.startswith("torch") for r in needs) == (name == "segmenter"), name
    assert dg.group_requirements("arm") == ["ruckig>=0.19"]


def test_a_service_whose_group_is_missing_is_refused_with_the_command_that_installs_it(monkeypatch):
    monkeypatch.setattr(dg, "missing", lambda requirements: [r for r in requirements if r.startswith("ruckig")])
    with pytest.raises(ConfigError, match=r"arm_jaco needs ruckig>=0.19.*pip install 'hairbot\[arm\]'"):
        dg.check_service("arm_jaco")
    dg.check_service("ui_bridge")  # nothing of its group is missing


def test_up_installs_only_what_is_missing(monkeypatch):
    calls = []
    monkeypatch.setattr(dg, "missing", lambda requirements: ["aiohttp>=3.9"])
    monkeypatch.setattr(dg.subprocess, "run", lambda argv: calls.append(argv) or type("Done", (), {"returncode": 0}))
    dg.install_missing("all")
    assert calls and calls[0][1:] == ["-m", "pip", "install", "aiohttp>=3.9"]
    monkeypatch.setattr(dg.subprocess, "run", lambda argv: type("Done", (), {"returncode": 1}))
    with pytest.raises(ConfigError, match="install them by hand"):
        dg.install_missing("all")
    calls.clear()
    monkeypatch.setattr(dg, "missing", lambda requirements: [])
    monkeypatch.setattr(dg.subprocess, "run", lambda argv: calls.append(argv))
    dg.install_missing("all")
    assert calls == []
