"""Key expressions of the bus.

Every key is `[PREFIX/]NAME`, where NAME is one of the topics in `common.topics` (for example
`camera/rgbd`) and PREFIX is an optional namespace from config, one per robot (`lab2/jaco1`).
Liveliness tokens are `[PREFIX/]alive/SERVICE`.
"""

from __future__ import annotations

import re

_CHUNK = re.compile(r"^[A-Za-z0-9_\-.]+$")


def validate_prefix(prefix: str) -> str:
    """Return `prefix` normalised (no surrounding slashes) or raise ValueError saying why."""
    prefix = prefix.strip().strip("/")
    if not prefix:
        return ""
    for chunk in prefix.split("/"):
        if not _CHUNK.match(chunk):
            raise ValueError(
                f"bad bus prefix {prefix!r}: each '/'-separated part must be non-empty and use only "
                "letters, digits, '_', '-' or '.' (no wildcards)"
            )
    return prefix


def key(name: str, prefix: str = "") -> str:
    """The key expression of topic `name` under `prefix`: key("camera/rgbd", "lab") -> "lab/camera/rgbd"."""
    name = name.strip("/")
    if not name or any(not _CHUNK.match(c) for c in name.split("/")):
        raise ValueError(f"bad topic name {name!r}")
    prefix = validate_prefix(prefix)
    return f"{prefix}/{name}" if prefix else name


def liveliness_key(service: str, prefix: str = "") -> str:
    """The liveliness token a running service declares: "alive/segmenter"."""
    return key(f"alive/{service}", prefix)


def liveliness_pattern(prefix: str = "") -> str:
    """Matches every service's liveliness token under `prefix`."""
    return key("alive", prefix) + "/*"


def service_of_liveliness_key(key_expr: str, prefix: str = "") -> str:
    """Inverse of `liveliness_key`: "lab/alive/planner" -> "planner"."""
    head = key("alive", prefix) + "/"
    if not key_expr.startswith(head):
        raise ValueError(f"{key_expr!r} is not a liveliness key under prefix {prefix!r}")
    return key_expr[len(head):]


def topic_of(key_expr: str, prefix: str = "") -> str:
    """Inverse of `key`: the topic name of a full key under `prefix`."""
    prefix = validate_prefix(prefix)
    if not prefix:
        return key_expr
    if not key_expr.startswith(prefix + "/"):
        raise ValueError(f"{key_expr!r} is not under prefix {prefix!r}")
    return key_expr[len(prefix) + 1:]
