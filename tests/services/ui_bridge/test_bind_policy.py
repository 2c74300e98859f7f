"""Loopback only unless a token is set; tokens compared in constant time; foreign WebSockets refused."""

import pytest

from common.config import Config
from common.errors import ConfigError
from services.ui_bridge.bind_policy import (
    bind_refusal,
    is_loopback,
    same_origin,
    token_matches,
)
from services.ui_bridge.main import Settings

TOKEN = "a-long-enough-token-123"


@pytest.mark.parametrize("host", ["127.0.0.1", "127.5.5.5", "::1", "[::1]", "localhost", "LOCALHOST"])
def test_loopback_hosts(host):
    assert is_loopback(host)
    assert bind_refusal(host, "") is None


@pytest.mark.parametrize("host", ["0.0.0.0", "::", "192.168.1.20", "10.0.0.1", "robot.local", "example.com"])
def test_other_hosts_need_a_token(host):
    assert not is_loopback(host)
    why = bind_refusal(host, "")
    assert why is not None and "token" in why and host in why
    assert bind_refusal(host, TOKEN) is None


def test_a_short_token_is_refused_everywhere():
    assert "at least 16" in bind_refusal("127.0.0.1", "short")
    assert "at least 16" in bind_refusal("0.0.0.0", "short")


def test_token_matches():
    assert token_matches(TOKEN, TOKEN)
    assert not token_matches(TOKEN[:-1], TOKEN)
    assert not token_matches("", TOKEN)
    assert not token_matches(None, TOKEN)


def test_same_origin():
    assert same_origin("http://127.0.0.1:8080", "127.0.0.1:8080")
    assert same_origin(None, "127.0.0.1:8080")  # not a browser
    assert not same_origin("http://evil.example", "127.0.0.1:8080")
    assert not same_origin("http://127.0.0.1:9999", "127.0.0.1:8080")
    assert not same_origin("null", "127.0.0.1:8080")
    assert not same_origin("file://127.0.0.1:8080", "127.0.0.1:8080")


def test_the_service_config_refuses_a_public_host_without_a_token_and_says_why():
    with pytest.raises(ConfigError, match=r"\[ui_bridge\] host = '0.0.0.0' would let other machines drive the arm"):
        Config.load(None, ["ui_bridge.host=0.0.0.0"], env={}).section("ui_bridge", Settings)
    s = Config.load(None, ["ui_bridge.host=0.0.0.0", f"ui_bridge.token={TOKEN}"], env={}).section("ui_bridge", Settings)
    assert s.host == "0.0.0.0" and s.token == TOKEN


def test_host_names_and_the_allow_list():
    from services.ui_bridge.bind_policy import host_allowed, host_name

    assert [host_name(h) for h in ("LocalHost:8080", "[::1]:8080", "::1", "127.0.0.1", None)] == ["localhost", "::1", "::1", "127.0.0.1", ""]
    assert host_allowed("localhost:8080", ()) and host_allowed("[::1]:80", ()) and host_allowed("127.0.0.1", ())
    assert not host_allowed("evil.example:8080", ()) and not host_allowed("", ()) and not host_allowed(None, ())
    assert host_allowed("Tablet.Home:8080", ["tablet.home"]) and not host_allowed("tablet.home.evil.example", ["tablet.home"])
