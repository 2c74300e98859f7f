import pytest

from common import keys


def test_key_without_and_with_prefix():
    assert keys.key("camera/rgbd") == "camera/rgbd"
    assert keys.key("camera/rgbd", "lab2/jaco1") == "lab2/jaco1/camera/rgbd"
    assert keys.key("hair/mask", "/lab/") == "lab/hair/mask"


@pytest.mark.parametrize("prefix", ["a/*", "a//b", "x$y", "a/**", "with space", "a?b", "a#b"])
def test_bad_prefix_is_rejected_with_reason(prefix):
    with pytest.raises(ValueError, match="bad bus prefix"):
        keys.key("camera/rgbd", prefix)


def test_liveliness_round_trip():
    k = keys.liveliness_key("planner", "lab")
    assert k == "lab/alive/planner"
    assert keys.service_of_liveliness_key(k, "lab") == "planner"
    assert keys.liveliness_pattern("lab") == "lab/alive/*"
    with pytest.raises(ValueError):
        keys.service_of_liveliness_key("other/alive/planner", "lab")


def test_topic_of_inverts_key():
    assert keys.topic_of(keys.key("arm/stop", "r1"), "r1") == "arm/stop"
    assert keys.topic_of("arm/stop") == "arm/stop"
    with pytest.raises(ValueError):
        keys.topic_of("r2/arm/stop", "r1")
