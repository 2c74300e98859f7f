"""The user's settings: validated with the message's own ranges, saved atomically, restored after a restart."""

import json

import pytest

from common.errors import MessageError
from common.messages import UserSettings
from services.ui_bridge.settings_store import (
    SettingsStore,
    as_dict,
    default_settings_path,
    field_limits,
    with_changes,
)


def test_missing_file_gives_the_defaults(tmp_path):
    settings, warning = SettingsStore(tmp_path / "none.json").load()
    assert settings == UserSettings(stamp_ns=settings.stamp_ns) and warning == ""


def test_saved_settings_come_back(tmp_path):
    store = SettingsStore(tmp_path / "deep" / "ui.json")
    changed = with_changes(UserSettings(), {"force_limit_n": 3.5, "comb_speed_m_s": 0.1, "method": "mesh", "straightness": 0.2,
                                            "profile": "ada"})
    store.save(changed)
    loaded, warning = SettingsStore(store.path).load()
    assert warning == ""
    assert as_dict(loaded) == {"force_limit_n": 3.5, "comb_speed_m_s": 0.1, "method": "mesh", "straightness": 0.2, "profile": "ada"}
    assert json.loads(store.path.read_text())["method"] == "mesh"
    assert not list(store.path.parent.glob("*.tmp"))


@pytest.mark.parametrize("changes, words", [
    ({"force_limit_n": 16.0}, "force_limit_n: 16.0 is above the maximum 15.0"),
    ({"comb_speed_m_s": 0.0}, "comb_speed_m_s: 0.0 is below the minimum 0.01"),
    ({"method": "spiral"}, "'spiral' is not one of image, straight, mesh"),
    ({"straightness": "high"}, "straightness: expected float"),
    ({"profile": "../../etc"}, "profile '../../etc': use 1-32 letters, digits, - or _"),
    ({"colour": "red"}, "unknown setting(s) colour"),
])
def test_bad_changes_are_refused_with_the_reason(changes, words):
    with pytest.raises(MessageError) as err:
        with_changes(UserSettings(), changes)
    assert words in str(err.value)


@pytest.mark.parametrize("content", ["not json", "[1, 2]", '{"force_limit_n": 99}'])
def test_an_unusable_file_falls_back_to_the_defaults_with_a_warning(tmp_path, content):
    path = tmp_path / "ui.json"
    path.write_text(content)
    settings, warning = SettingsStore(path).load()
    assert as_dict(settings) == as_dict(UserSettings())
    assert str(path) in warning and "defaults" in warning


def test_default_path_follows_xdg(tmp_path):
    assert default_settings_path({"XDG_CONFIG_HOME": str(tmp_path)}) == tmp_path / "hairbot" / "ui_settings.json"
    assert default_settings_path({}).parts[-3:] == (".config", "hairbot", "ui_settings.json")


def test_field_limits_for_the_page():
    limits = field_limits()
    assert set(limits) == {"force_limit_n", "comb_speed_m_s", "method", "straightness", "profile"}
    assert (limits["force_limit_n"]["lo"], limits["force_limit_n"]["hi"]) == (0.5, 15.0)
    assert limits["method"]["choices"] == ("image", "straight", "mesh")
