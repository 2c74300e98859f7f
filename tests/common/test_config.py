import pytest

from common.bus import BusSettings
from common.config import Config
from common.errors import ConfigError
from common.runtime import LogSettings


def test_precedence_defaults_file_env_flags(tmp_path):
    f = tmp_path / "h.toml"
    f.write_text('[bus]\nprefix = "from_file"\nshm_pool_mb = 64\n[log]\nlevel = "debug"\n')
    cfg = Config.load(f, ["bus.prefix=from_flag"], env={"HAIRBOT__BUS__SHM_POOL_MB": "32"})
    bus = cfg.section("bus", BusSettings)
    assert (bus.prefix, bus.shm_pool_mb, bus.mode) == ("from_flag", 32, "client")
    assert cfg.section("log", LogSettings).level == "debug"


def test_env_names_the_config_file(tmp_path):
    f = tmp_path / "h.toml"
    f.write_text('[bus]\nprefix = "lab"\n')
    assert Config.load(None, env={"HAIRBOT_CONFIG": str(f)}).section("bus", BusSettings).prefix == "lab"


def test_bad_choice_names_key_and_allowed_values():
    cfg = Config.load(None, ["bus.mode=router"], env={})
    with pytest.raises(ConfigError, match=r"\[bus\] mode = 'router'.*allowed: client, peer"):
        cfg.section("bus", BusSettings)


def test_out_of_range_and_wrong_type():
    with pytest.raises(ConfigError, match=r"shm_pool_mb.*above the maximum.*allowed: int in \[0, 4096\]"):
        Config.load(None, ["bus.shm_pool_mb=99999"], env={}).section("bus", BusSettings)
    with pytest.raises(ConfigError, match=r"compress_images.*expected bool"):
        Config.load(None, ["bus.compress_images=maybe"], env={}).section("bus", BusSettings)


def test_unknown_key_and_section_are_rejected():
    with pytest.raises(ConfigError, match="unknown key.*prefx.*known keys: mode"):
        Config.load(None, ["bus.prefx=lab"], env={}).section("bus", BusSettings)
    with pytest.raises(ConfigError, match="unknown config section.*segmentr"):
        Config.load(None, ["segmentr.alpha=1"], env={}).check_sections({"segmenter", "bus"})


def test_bad_prefix_and_bad_file(tmp_path):
    with pytest.raises(ConfigError, match="bad bus prefix"):
        Config.load(None, ["bus.prefix=a/*"], env={}).section("bus", BusSettings)
    with pytest.raises(ConfigError, match="does not exist"):
        Config.load(tmp_path / "nope.toml", env={})
    bad = tmp_path / "bad.toml"
    bad.write_text("[bus\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        Config.load(bad, env={})


def test_list_values_from_flags():
    cfg = Config.load(None, ['bus.connect=["tcp/10.0.0.2:7447", "tcp/10.0.0.3:7447"]'], env={})
    assert cfg.section("bus", BusSettings).connect == ["tcp/10.0.0.2:7447", "tcp/10.0.0.3:7447"]
