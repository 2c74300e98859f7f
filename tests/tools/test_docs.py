"""The generated public docs match the code, and the example config is a valid, complete config."""

from common.config import Config
from services import SERVICES, main_module
from tools.docs import OUTPUTS, REPO


def test_generated_files_are_up_to_date():
    for rel, make in OUTPUTS.items():
        assert (REPO / rel).read_text() == make(), f"{rel} is stale: run `python -m tools.docs`"


def test_example_config_loads_and_validates_every_section():
    cfg = Config.load(REPO / "config/hairbot.example.toml", env={})
    cfg.check_sections({*SERVICES, "bus", "router", "log", "priority", "rerun", "sim", "safety"})
    for name in SERVICES:
        cfg.section(name, main_module(name).Settings)
