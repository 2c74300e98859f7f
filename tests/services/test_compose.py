"""docker-compose.yml parses (docker-compose v1 validates it without an engine) and matches `hairbot up`."""

from __future__ import annotations

import os
import shutil
import subprocess

import pytest
import yaml

from services import SERVICES
from tests.conftest import REPO
from tools.dependency_groups import SERVICE_GROUPS, group_requirements

COMPOSE = os.environ.get("HAIRBOT_COMPOSE_BIN") or shutil.which("docker-compose")


def test_services_match_what_hairbot_up_starts():
    spec = yaml.safe_load((REPO / "docker-compose.yml").read_text())
    services = spec["services"]
    assert set(services) == {"certs", "zenoh", *SERVICES}
    assert services["zenoh"]["command"] == ["run", "router"]
    for name in SERVICES:
        assert services[name]["command"] == ["run", name]
        assert services[name]["environment"]["HAIRBOT__BUS__CONNECT"] == '["tls/zenoh:7447"]'


def test_the_bus_is_authenticated_as_under_hairbot_up():
    """Issue 25: TLS with mutual authentication and the router's access control in containers too;
    the router's certificate names the host the services reach it by."""
    services = yaml.safe_load((REPO / "docker-compose.yml").read_text())["services"]
    certs = services["certs"]
    assert certs["command"][:2] == ["certs", "/certs"] and certs["command"][certs["command"].index("--hosts") + 1] == "zenoh"
    assert services["zenoh"]["depends_on"]["certs"]["condition"] == "service_completed_successfully"
    assert services["zenoh"]["environment"]["HAIRBOT__ROUTER__LISTEN"] == '["tls/0.0.0.0:7447"]'
    for name in ("zenoh", *SERVICES):
        assert services[name]["environment"]["HAIRBOT__BUS__CERTS_DIR"] == "/certs", name
        assert "certs:/certs:ro" in services[name]["volumes"], name


def test_each_service_has_an_image_of_its_own_dependency_group():
    """One image per role, built with the service's group (plus "sim" for the simulated camera
    and arm of the default); only the segmenter's image has torch."""
    services = yaml.safe_load((REPO / "docker-compose.yml").read_text())["services"]
    images = {services[name]["image"] for name in SERVICES}
    assert len(images) == len(SERVICES)
    for name in SERVICES:
        groups = services[name]["build"]["args"]["GROUP"].split(",")
        assert SERVICE_GROUPS[name] in groups
        assert set(groups) <= {SERVICE_GROUPS[name], "sim"}
        requirements = [r for g in groups for r in group_requirements(g)]
        assert any(r.startswith("torch") for r in requirements) == (name == "segmenter"), name
    for name, svc in services.items():
        for port in svc.get("ports", []):
            assert port.startswith("127.0.0.1:"), f"{name} publishes {port} beyond loopback"


@pytest.mark.skipif(COMPOSE is None, reason="docker-compose v1 not installed (.ci/run installs it)")
def test_docker_compose_config_validates():
    for files in (["docker-compose.yml"], ["docker-compose.yml", "docker-compose.gpu.yml"]):
        args = [a for f in files for a in ("-f", f)]
        out = subprocess.run([COMPOSE, *args, "config", "--services"], cwd=REPO, capture_output=True, text=True, timeout=120)
        assert out.returncode == 0, out.stderr
        assert set(out.stdout.split()) == {"certs", "zenoh", *SERVICES}
