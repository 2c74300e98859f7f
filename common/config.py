"""One config file for the whole deployment; each service reads its own section.

Sources, later ones winning: the defaults in each service's `Settings` dataclass, the TOML file
(`--config FILE` or $HAIRBOT_CONFIG; `config/hairbot.example.toml` documents every key), environment
variables `HAIRBOT__SECTION__KEY=value`, and `--set section.key=value` flags. Values from env and
flags are parsed as TOML values (`5`, `0.2`, `true`, `["a", "b"]`), falling back to a plain string.
Unknown sections or keys and out-of-range values are rejected at start with a ConfigError that
names the key and what is allowed.
"""

from __future__ import annotations

import dataclasses
import os
import tomllib
import typing
from pathlib import Path
from typing import Any, Mapping, TypeVar

from common.errors import ConfigError, MessageError
from common.wire import spec_of, validate_value

T = TypeVar("T")
ENV_PREFIX = "HAIRBOT__"


def _parse_scalar(text: str) -> Any:
    try:
        return tomllib.loads(f"x = {text}")["x"]
    except tomllib.TOMLDecodeError:
        return text


def _set_dotted(tree: dict[str, Any], dotted: str, value: Any, origin: str) -> None:
    section, sep, name = dotted.partition(".")
    if not sep or not section or not name or "." in name:
        raise ConfigError(f"{origin}: {dotted!r} must be SECTION.KEY, e.g. segmenter.alpha")
    tree.setdefault(section, {})[name] = value


class Config:
    """The merged configuration tree: {section: {key: value}}."""

    def __init__(self, tree: Mapping[str, Mapping[str, Any]] | None = None, source: str = "defaults"):
        self.tree = {k: dict(v) for k, v in (tree or {}).items()}
        self.source = source

    @classmethod
    def load(cls, path: str | os.PathLike | None = None, overrides: list[str] | tuple[str, ...] = (),
             env: Mapping[str, str] | None = None) -> Config:
        env = os.environ if env is None else env
        path = path or env.get("HAIRBOT_CONFIG") or None
        tree: dict[str, Any] = {}
        if path:
            p = Path(path)
            if not p.is_file():
                raise ConfigError(f"config file {p} does not exist (see config/hairbot.example.toml)")
            try:
                tree = tomllib.loads(p.read_text())
            except tomllib.TOMLDecodeError as exc:
                raise ConfigError(f"config file {p} is not valid TOML: {exc}") from None
            for section, values in tree.items():
                if not isinstance(values, dict):
                    raise ConfigError(f"{p}: top-level key {section!r} must be a [section]")
        for name, text in env.items():
            if name.startswith(ENV_PREFIX):
                _set_dotted(tree, name[len(ENV_PREFIX):].lower().replace("__", ".", 1), _parse_scalar(text), f"env {name}")
        for item in overrides:
            dotted, sep, text = item.partition("=")
            if not sep:
                raise ConfigError(f"--set {item!r}: expected SECTION.KEY=VALUE")
            _set_dotted(tree, dotted.strip(), _parse_scalar(text.strip()), "--set")
        return cls(tree, str(path or "defaults"))

    def section(self, name: str, settings_cls: type[T]) -> T:
        """Build `settings_cls` from section `name`, validating every value."""
        values = dict(self.tree.get(name, {}))
        return build_settings(settings_cls, values, name)

    def check_sections(self, known: set[str]) -> None:
        unknown = sorted(set(self.tree) - known)
        if unknown:
            raise ConfigError(f"unknown config section(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}")


def build_settings(settings_cls: type[T], values: dict[str, Any], section: str) -> T:
    hints = typing.get_type_hints(settings_cls)
    fields = {f.name: f for f in dataclasses.fields(settings_cls)}
    unknown = sorted(set(values) - set(fields))
    if unknown:
        raise ConfigError(f"[{section}] unknown key(s) {', '.join(unknown)}; known keys: {', '.join(fields)}")
    checked = {}
    for name, value in values.items():
        hint, s = hints[name], spec_of(fields[name])
        if hint is list[str] and isinstance(value, str):
            value = [v for v in value.split(",") if v]
        try:
            checked[name] = validate_value(settings_cls, name, value, hint, s)
        except MessageError as exc:
            allowed = _allowed(hint, s)
            raise ConfigError(f"[{section}] {name} = {value!r}: {str(exc).split(': ', 1)[-1]}{allowed}") from None
    try:
        return settings_cls(**checked)
    except (ValueError, TypeError) as exc:  # __post_init__ cross-field checks
        raise ConfigError(f"[{section}] {exc}") from None


def _allowed(hint: Any, s: Any) -> str:
    if s.choices:
        return f" (allowed: {', '.join(s.choices)})"
    if s.lo is not None or s.hi is not None:
        return f" (allowed: {getattr(hint, '__name__', hint)} in [{s.lo}, {s.hi}])"
    return f" (expected {getattr(hint, '__name__', str(hint))})"


def settings_doc(settings_cls: type) -> list[tuple[str, Any, str]]:
    """(key, default, doc) of each setting, for the example config and READMEs."""
    out = []
    for f in dataclasses.fields(settings_cls):
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc]
        out.append((f.name, default, spec_of(f).doc))
    return out


def add_config_arguments(parser: Any) -> None:
    """The --config/--set flags every command that joins the bus takes."""
    parser.add_argument("--config", metavar="FILE", help="TOML config (default: $HAIRBOT_CONFIG, else built-in defaults)")
    parser.add_argument("--set", metavar="SECTION.KEY=VALUE", action="append", default=[], dest="overrides",
                        help="override one setting, e.g. --set bus.prefix=lab1 (repeatable)")


def config_from_args(args: Any) -> Config:
    return Config.load(args.config, args.overrides)
