"""Shared fixtures: `hairbot plan` runs on the planner tests' synthetic hair (tests/services/planner/conftest.py)."""

from tests.services.planner.conftest import wavy_hair  # noqa: F401 (fixture)
