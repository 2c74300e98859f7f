"""The planner service (its logic lands with its own issue; the bus wiring is real now)."""

from __future__ import annotations

from dataclasses import dataclass

from common.runtime import ServiceContext, consume


@dataclass(kw_only=True)
class Settings:
    """[planner]: no settings yet."""


def run(ctx: ServiceContext) -> None:
    consume(ctx)
