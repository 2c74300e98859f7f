"""Who may reach the page: loopback only, unless an access token is configured.

The page moves a robot arm next to someone's head, so it is never exposed beyond this machine by
accident: binding to any other address needs a token, and with a token set every page load and
WebSocket must present it (as `?token=...` once, then as a cookie the server sets).
"""

from __future__ import annotations

import hmac
import ipaddress

MIN_TOKEN_CHARS = 16
LOOPBACK_NAMES = ("localhost",)


def is_loopback(host: str) -> bool:
    """Whether `host` (an IP address or `localhost`) only accepts connections from this machine."""
    if host.lower() in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False  # a host name could resolve anywhere


def bind_refusal(host: str, token: str) -> str | None:
    """Why the bridge must not start with these settings, in plain words; None when it may."""
    if token and len(token) < MIN_TOKEN_CHARS:
        return f"token must be at least {MIN_TOKEN_CHARS} characters (e.g. `python -c 'import secrets; print(secrets.token_urlsafe(24))'`)"
    if not is_loopback(host) and not token:
        return (f"host = {host!r} would let other machines drive the arm: set [ui_bridge] token "
                "(at least 16 random characters) to allow it, or keep host = 127.0.0.1")
    return None


def token_matches(given: str | None, expected: str) -> bool:
    """Constant-time comparison, so the token cannot be guessed from response times."""
    return bool(given) and hmac.compare_digest(given.encode(), expected.encode())


LOOPBACK_HOSTS = ("localhost", "127.0.0.1", "::1")


def host_name(host_header: str | None) -> str:
    """The name in a Host header (or an Origin's host part), without the port; lower case."""
    text = (host_header or "").strip().lower()
    if text.startswith("["):  # [::1]:8080
        return text[1:text.find("]")] if "]" in text else ""
    return text.rsplit(":", 1)[0] if text.count(":") == 1 else text


def host_allowed(host_header: str | None, allowed: tuple[str, ...] | list[str]) -> bool:
    """Whether a request's Host names this machine's page by a name it answers to without a token.

    A web site can rebind its own name to 127.0.0.1 (DNS rebinding): its pages then reach the
    bridge with Host and Origin both its name, and they match each other; only a list of the
    names the page is known by tells them apart."""
    name = host_name(host_header)
    return bool(name) and name in {h.lower().strip("[]") for h in (*LOOPBACK_HOSTS, *allowed)}


def same_origin(origin: str | None, host_header: str | None) -> bool:
    """Whether a WebSocket's Origin is the page's own (`http://HOST[:PORT]`).

    Browsers let any web site open a WebSocket to 127.0.0.1; only the Origin header tells the
    bridge's own page from a foreign one, so a foreign origin is refused. Non-browser clients
    send no Origin and are allowed (the token, when set, still applies)."""
    if origin is None:
        return True
    scheme, sep, rest = origin.partition("://")
    return bool(sep) and scheme in ("http", "https") and host_header is not None and rest.lower() == host_header.lower()
