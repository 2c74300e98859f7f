"""Hairstyle descriptions: length, curl, colour, parting, flow and how teased (messy) the hair is.

A style plus a seed fully determines the hair the world grows (see strands.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LENGTHS = ("short", "medium", "long")
CURLS = ("straight", "wavy", "curly")
COLORS = ("black", "brown", "auburn", "blond", "grey")
# Colours a style may have that datasets never sample: the people the shipped network was not
# trained on, for teaching it one (benchmarks/teach_person.py).
UNTRAINED_COLORS = ("blue-black",)
PARTINGS = ("centre", "left", "right", "none")
# Flow: where the groomed hair is swept. "down" falls naturally; "back" is swept towards the
# back of the head; "left"/"right" are side-swept towards the person's left (+y) or right (-y).
FLOWS = ("down", "back", "left", "right")

# Hair length from root to tip along the strand, metres (the paper's short/medium/long wigs).
LENGTH_M = {"short": 0.06, "medium": 0.17, "long": 0.36}
# Thickness of the hair layer above the scalp when groomed, metres.
LAYER_M = {"short": 0.010, "medium": 0.016, "long": 0.020}
# Curl: (wavelength m, amplitude m); straight hair has none.
CURL_SHAPE = {"straight": (1.0, 0.0), "wavy": (0.08, 0.006), "curly": (0.024, 0.006)}
STYLE_NAMES = tuple(f"{length}-{curl}" for length in LENGTHS for curl in CURLS)
_ALIASES = {"blonde": "blond", "gray": "grey", "center": "centre"}


def _check(name: str, value: str, allowed: tuple[str, ...]) -> str:
    value = _ALIASES.get(value.lower(), value.lower())
    if value not in allowed:
        raise ValueError(f"unknown {name} {value!r}; allowed: {', '.join(allowed)}")
    return value


@dataclass(frozen=True)
class HairStyle:
    """One hairstyle. `teased` in [0, 1]: 0 is freshly groomed, 1 very messy (like the paper's
    teased wigs before combing). `density` scales the number of strands (1 = full head)."""

    length: str = "medium"
    curl: str = "straight"
    color: str = "brown"
    parting: str = "centre"
    flow: str = "down"
    teased: float = 0.5
    density: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "length", _check("length", self.length, LENGTHS))
        object.__setattr__(self, "curl", _check("curl", self.curl, CURLS))
        object.__setattr__(self, "color", _check("colour", self.color, COLORS + UNTRAINED_COLORS))
        object.__setattr__(self, "parting", _check("parting", self.parting, PARTINGS))
        object.__setattr__(self, "flow", _check("flow", self.flow, FLOWS))
        if not 0.0 <= self.teased <= 1.0:
            raise ValueError(f"teased must be in [0, 1], got {self.teased}")
        if not 0.0 < self.density <= 4.0:
            raise ValueError(f"density must be in (0, 4], got {self.density}")

    @property
    def name(self) -> str:
        """The LENGTH-CURL name, e.g. "long-wavy"."""
        return f"{self.length}-{self.curl}"

    @classmethod
    def parse(cls, text: str, color: str = "brown", **fields: object) -> HairStyle:
        """Parse "LENGTH-CURL" (e.g. "long-wavy"); other fields as keywords."""
        parts = text.strip().lower().split("-")
        if len(parts) != 2:
            raise ValueError(
                f"style {text!r} is not LENGTH-CURL; lengths: {', '.join(LENGTHS)}; curls: {', '.join(CURLS)}"
            )
        return cls(length=parts[0], curl=parts[1], color=color, **fields)  # type: ignore[arg-type]

    @classmethod
    def sample(cls, rng: np.random.Generator, density: float = 1.0) -> HairStyle:
        """A random style for datasets: every length, curl, colour, parting and flow, teased 0..1."""
        return cls(
            length=str(rng.choice(LENGTHS)),
            curl=str(rng.choice(CURLS)),
            color=str(rng.choice(COLORS)),
            parting=str(rng.choice(PARTINGS)),
            flow=str(rng.choice(FLOWS, p=[0.55, 0.25, 0.1, 0.1])),
            teased=float(rng.uniform(0.0, 1.0)),
            density=density,
        )
