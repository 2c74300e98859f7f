import numpy as np
import pytest

from sim_world.style import COLORS, CURLS, LENGTHS, STYLE_NAMES, HairStyle


def test_parse_reads_length_curl_and_colour():
    style = HairStyle.parse("long-wavy", color="auburn")
    assert (style.length, style.curl, style.color, style.name) == ("long", "wavy", "auburn", "long-wavy")


def test_aliases_are_normalised():
    assert HairStyle.parse("Short-Curly", color="blonde").color == "blond"
    assert HairStyle(color="gray", parting="center").parting == "centre"


@pytest.mark.parametrize("text", ["long", "long-wavy-extra", "huge-wavy", "long-frizzy"])
def test_bad_style_names_list_the_allowed_values(text):
    with pytest.raises(ValueError) as err:
        HairStyle.parse(text)
    assert "short" in str(err.value) or "straight" in str(err.value)


def test_bad_colour_lists_colours():
    with pytest.raises(ValueError, match="auburn"):
        HairStyle.parse("long-wavy", color="pink")


def test_teased_out_of_range_is_rejected():
    with pytest.raises(ValueError):
        HairStyle(teased=1.5)


def test_sampler_is_seeded_and_covers_every_value():
    a = [HairStyle.sample(np.random.default_rng([3, i])) for i in range(300)]
    b = [HairStyle.sample(np.random.default_rng([3, i])) for i in range(300)]
    assert a == b
    assert {s.length for s in a} == set(LENGTHS) and {s.curl for s in a} == set(CURLS)
    assert {s.color for s in a} == set(COLORS)
    assert len(STYLE_NAMES) == 9 and "medium-curly" in STYLE_NAMES
