"""The web server in-process: token, cookie, Origin check, the WebSocket's first messages, POST /stop, a busy port."""

import asyncio
import json
import logging
import socket

import aiohttp
import pytest

from common.errors import ConfigError
from services.ui_bridge.bridge import Bridge
from services.ui_bridge.settings_store import SettingsStore
from services.ui_bridge.web_server import WebServer
from tests.conftest import free_port

TOKEN = "test-token-0123456789"


@pytest.fixture
def server(tmp_path):
    sent = []
    srv = WebServer(lambda: Bridge(lambda t, m: sent.append((t, m)), SettingsStore(tmp_path / "ui.json"), logging.getLogger("t")),
                    "127.0.0.1", free_port(), TOKEN)
    srv.start()
    yield srv, sent
    srv.stop()


def run(body):
    return asyncio.run(body())


def test_the_page_needs_the_token_then_the_cookie_does(server):
    srv, _ = server
    base = f"http://127.0.0.1:{srv.port}"

    async def body():
        # unsafe=True: aiohttp's jar drops cookies of IP-address hosts by default; browsers keep them
        async with aiohttp.ClientSession(cookie_jar=aiohttp.CookieJar(unsafe=True)) as http:
            async with http.get(base + "/") as r:
                assert r.status == 401 and "?token=" in await r.text()
            async with http.get(base + "/?token=wrong-token-0123456789") as r:
                assert r.status == 401
            async with http.get(base + f"/?token={TOKEN}") as r:
                assert r.status == 200 and "camera view" in await r.text()
            async with http.get(base + "/static/app.js") as r:  # the cookie set above
                assert r.status == 200 and "WebSocket" in await r.text()
        async with aiohttp.ClientSession() as fresh:
            async with fresh.get(base + "/static/app.js") as r:
                assert r.status == 401
    run(body)


def test_a_websocket_from_another_site_is_refused(server):
    srv, _ = server

    async def body():
        async with aiohttp.ClientSession() as http:
            with pytest.raises(aiohttp.WSServerHandshakeError) as err:
                await http.ws_connect(f"http://127.0.0.1:{srv.port}/ws?token={TOKEN}", headers={"Origin": "http://evil.example"})
            assert err.value.status == 403
    run(body)


def test_the_websocket_starts_with_the_whole_state_and_stop_goes_on_the_bus(server):
    srv, sent = server

    async def body():
        async with aiohttp.ClientSession() as http:
            async with http.ws_connect(f"http://127.0.0.1:{srv.port}/ws?token={TOKEN}",
                                       headers={"Origin": f"http://127.0.0.1:{srv.port}"}) as ws:
                kinds = set()
                while len(kinds) < 4:
                    kinds.add(json.loads((await ws.receive(timeout=5)).data)["type"])
                assert kinds == {"session", "services", "settings", "arm"}
                await ws.send_str('{"type": "stop"}')
                for _ in range(50):
                    if sent:
                        break
                    await asyncio.sleep(0.02)
        assert sent and sent[0][0] == "arm/stop" and sent[0][1].source == "ui"
    run(body)


def test_post_stop_works_without_a_websocket(server):
    srv, sent = server

    async def body():
        async with aiohttp.ClientSession() as http:
            async with http.post(f"http://127.0.0.1:{srv.port}/stop?token={TOKEN}") as r:
                assert r.status == 200
    run(body)
    assert [t for t, _ in sent] == ["arm/stop"]


def test_a_busy_port_is_a_clear_error(tmp_path):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        srv = WebServer(lambda: Bridge(lambda t, m: None, SettingsStore(tmp_path / "ui.json"), logging.getLogger("t")),
                        "127.0.0.1", port, "")
        with pytest.raises(ConfigError, match=f"cannot serve on 127.0.0.1:{port}.*set \\[ui_bridge\\] port"):
            srv.start()


@pytest.fixture
def open_server(tmp_path):
    """No token, as on the simulated default: loopback names only, or those allowed."""
    sent = []
    srv = WebServer(lambda: Bridge(lambda t, m: sent.append((t, m)), SettingsStore(tmp_path / "ui.json"), logging.getLogger("t")),
                    "127.0.0.1", free_port(), "", allowed_hosts=("hairbot.local",))
    srv.start()
    yield srv, sent
    srv.stop()


def test_a_site_rebinding_its_name_to_this_machine_is_refused(open_server):
    """The attack of issue 25: a WebSocket with Host and Origin both http://evil.example:8080 was
    accepted, and / was served for any Host."""
    srv, sent = open_server
    base = f"http://127.0.0.1:{srv.port}"
    evil = f"evil.example:{srv.port}"

    async def body():
        async with aiohttp.ClientSession() as http:
            async with http.get(base + "/", headers={"Host": evil}) as r:
                assert r.status == 403 and "allowed_hosts" in await r.text()
            with pytest.raises(aiohttp.WSServerHandshakeError) as err:
                await http.ws_connect(base + "/ws", headers={"Host": evil, "Origin": f"http://{evil}"})
            assert err.value.status == 403
            async with http.post(base + "/stop", headers={"Host": evil}) as r:
                assert r.status == 403
            for name in (f"localhost:{srv.port}", f"127.0.0.1:{srv.port}", f"[::1]:{srv.port}", f"hairbot.local:{srv.port}"):
                async with http.get(base + "/", headers={"Host": name}) as r:
                    assert r.status == 200, name
            async with http.ws_connect(base + "/ws", headers={"Origin": base}) as ws:
                await ws.receive_json(timeout=5)
    run(body)


def test_json_nested_too_deep_is_dropped_and_stop_still_works(open_server):
    srv, sent = open_server
    base = f"http://127.0.0.1:{srv.port}"

    async def body():
        async with aiohttp.ClientSession() as http:
            async with http.ws_connect(base + "/ws", headers={"Origin": base}) as ws:
                await ws.send_str("[" * 60_000 + "]" * 60_000)
                await ws.send_str(json.dumps({"type": "settings", "values": {"force_limit_n": [[[[[[1]]]]]]}}))
                await ws.send_str(json.dumps({"type": "stop"}))
                for _ in range(50):
                    if any(t == "arm/stop" for t, _ in sent):
                        break
                    await asyncio.sleep(0.05)
        assert [t for t, _ in sent if t == "arm/stop"] == ["arm/stop"]
    run(body)
