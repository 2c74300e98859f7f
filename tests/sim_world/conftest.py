"""Shared small worlds: a reduced strand density keeps the whole folder within its time budget."""

from __future__ import annotations

import pytest

from sim_world.style import HairStyle
from sim_world.world import World


@pytest.fixture(scope="session")
def still_world() -> World:
    """Medium straight brown hair, studio look, the head held still."""
    return World(
        HairStyle.parse("medium-straight", color="brown", teased=0.2, density=0.5), seed=7, randomize="none", motion=0.0
    )


@pytest.fixture(scope="session")
def swaying_world() -> World:
    """Short wavy black hair, mild randomisation, the person swaying."""
    return World(HairStyle.parse("short-wavy", color="black", teased=0.4, density=0.4), seed=11, randomize="mild")
