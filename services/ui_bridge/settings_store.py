"""The user's settings (force limit, comb speed, path method, straightness, profile), kept in a JSON file.

They belong to the person being combed, so they survive restarts: every accepted change is written
at once (atomically: a crash never leaves half a file). Values are validated with the ranges of
`common.messages.UserSettings`, the same ones every receiver of `ui/settings` checks.
"""

from __future__ import annotations

import dataclasses
import json
import os
import typing
from pathlib import Path
from typing import Any

from common.errors import MessageError
from common.messages import UserSettings
from common.wire import spec_of, validate_value

USER_FIELDS = ("force_limit_n", "comb_speed_m_s", "method", "straightness", "profile")


def default_settings_path(env: typing.Mapping[str, str] | None = None) -> Path:
    """$XDG_CONFIG_HOME/hairbot/ui_settings.json, else ~/.config/hairbot/ui_settings.json."""
    env = os.environ if env is None else env
    base = Path(env["XDG_CONFIG_HOME"]) if env.get("XDG_CONFIG_HOME") else Path.home() / ".config"
    return base / "hairbot" / "ui_settings.json"


def field_limits() -> dict[str, dict[str, Any]]:
    """Per user field: lo/hi or choices, the default and the doc, for the page's controls."""
    hints = typing.get_type_hints(UserSettings)
    out = {}
    for f in dataclasses.fields(UserSettings):
        if f.name in USER_FIELDS:
            s = spec_of(f)
            out[f.name] = {"type": hints[f.name].__name__, "lo": s.lo, "hi": s.hi, "choices": s.choices,
                           "default": f.default, "doc": s.doc}
    return out


def with_changes(current: UserSettings, changes: dict[str, Any]) -> UserSettings:
    """`current` with `changes` applied; raises MessageError naming the field and the allowed range."""
    unknown = sorted(set(changes) - set(USER_FIELDS))
    if unknown:
        raise MessageError(f"unknown setting(s) {', '.join(unknown)}; settings: {', '.join(USER_FIELDS)}")
    hints = typing.get_type_hints(UserSettings)
    specs = {f.name: spec_of(f) for f in dataclasses.fields(UserSettings)}
    checked = {name: validate_value(UserSettings, name, value, hints[name], specs[name]) for name, value in changes.items()}
    changed = dataclasses.replace(current, **checked)
    changed.check()
    return changed


def as_dict(settings: UserSettings) -> dict[str, Any]:
    return {name: getattr(settings, name) for name in USER_FIELDS}


class SettingsStore:
    """Load and save one JSON file of user settings."""

    def __init__(self, path: Path):
        self.path = path

    def load(self) -> tuple[UserSettings, str]:
        """The stored settings and a warning ("" if none); defaults when the file is missing or unusable."""
        if not self.path.exists():
            return UserSettings(), ""
        try:
            raw = json.loads(self.path.read_text())
            if not isinstance(raw, dict):
                raise MessageError("expected a JSON object")
            return with_changes(UserSettings(), {k: v for k, v in raw.items() if k in USER_FIELDS}), ""
        except (OSError, ValueError, MessageError) as exc:
            return UserSettings(), f"could not read saved settings from {self.path} ({exc}); using the defaults"

    def save(self, settings: UserSettings) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_name(self.path.name + ".tmp")
        tmp.write_text(json.dumps(as_dict(settings), indent=2) + "\n")
        os.replace(tmp, self.path)
