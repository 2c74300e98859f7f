"""The web server (aiohttp) in its own thread: the page, its static files, the WebSocket and POST /stop.

The server's event loop runs the Bridge; the bus thread hands it messages with `submit`. With a
token configured, every request must carry it, as `?token=...` (the page is opened that way once)
or as the cookie set in return; WebSockets from another site's page are refused by their Origin. Without
a token, a request must name the page by a loopback name or one of `[ui_bridge] allowed_hosts` in
its Host header: a site that rebinds its own name to 127.0.0.1 is refused.
"""

from __future__ import annotations

import asyncio
import contextlib
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from aiohttp import WSMsgType, web

from common.errors import ConfigError
from services.ui_bridge.bind_policy import host_allowed, same_origin, token_matches
from services.ui_bridge.bridge import Bridge

STATIC = Path(__file__).resolve().parent / "static"
COOKIE = "hairbot_token"
TICK_S = 0.1  # heartbeat period: 10 Hz
START_TIMEOUT_S = 10.0


MAX_PAGE_MESSAGE_BYTES = 4 * 1024 * 1024  # a corrected mask as a PNG data URL is the largest


def make_app(bridge: Bridge, token: str = "", allowed_hosts: tuple[str, ...] = ()) -> web.Application:
    @web.middleware
    async def check_host(request: web.Request, handler: Callable) -> web.StreamResponse:
        if token or host_allowed(request.headers.get("Host"), allowed_hosts):
            return await handler(request)  # with a token, every request must present it (below)
        return web.Response(status=403, text="This page answers to http://127.0.0.1 or http://localhost on this machine. To open "
                                             "it by another name, add the name to [ui_bridge] allowed_hosts or set [ui_bridge] token.")

    @web.middleware
    async def require_token(request: web.Request, handler: Callable) -> web.StreamResponse:
        if not token:
            return await handler(request)
        given = request.query.get("token")
        if token_matches(given, token):
            response = await handler(request)
            if not response.prepared:  # a WebSocket has already sent its headers
                response.set_cookie(COOKIE, token, httponly=True, samesite="Strict")
            return response
        if token_matches(request.cookies.get(COOKIE), token):
            return await handler(request)
        return web.Response(status=401, text="This page needs its access token: open it as http://HOST:PORT/?token=TOKEN "
                                             "(the token is [ui_bridge] token in the config).")

    async def index(_request: web.Request) -> web.StreamResponse:
        return web.FileResponse(STATIC / "index.html", headers={"Cache-Control": "no-store"})

    async def stop(_request: web.Request) -> web.StreamResponse:
        bridge.stop()
        return web.Response(text="STOP sent")

    async def websocket(request: web.Request) -> web.StreamResponse:
        if not same_origin(request.headers.get("Origin"), request.headers.get("Host")):
            return web.Response(status=403, text="WebSocket from another site refused")
        ws = web.WebSocketResponse(heartbeat=None, max_msg_size=MAX_PAGE_MESSAGE_BYTES)
        await ws.prepare(request)
        client = bridge.connect(ws)
        pump = asyncio.create_task(client.pump(bridge.next_frame))
        try:
            async for msg in ws:
                if msg.type == WSMsgType.TEXT:
                    bridge.on_page(client, msg.data)
                elif msg.type == WSMsgType.ERROR:
                    break
        finally:
            bridge.disconnect(client)
            pump.cancel()
            with contextlib.suppress(asyncio.CancelledError, ConnectionError):
                await pump
        return ws

    app = web.Application(middlewares=[check_host, require_token])
    app.router.add_get("/", index)
    app.router.add_post("/stop", stop)
    app.router.add_get("/ws", websocket)
    app.router.add_static("/static/", STATIC, append_version=False)
    return app


class WebServer:
    """Runs `make_app` on host:port in a daemon thread with its own event loop."""

    def __init__(self, make_bridge: Callable[[], Bridge], host: str, port: int, token: str, allowed_hosts: tuple[str, ...] = ()):
        self._make_bridge, self.host, self.port, self.token = make_bridge, host, port, token
        self.allowed_hosts = allowed_hosts
        self.loop = asyncio.new_event_loop()
        self.bridge: Bridge | None = None
        self._started = threading.Event()
        self._error: BaseException | None = None
        self._stopping: asyncio.Event | None = None
        self._thread = threading.Thread(target=self._run, name="web", daemon=True)

    def start(self) -> None:
        """Start serving; raises ConfigError (with the reason) when the port cannot be bound."""
        self._thread.start()
        if not self._started.wait(START_TIMEOUT_S):
            raise ConfigError(f"[ui_bridge] the web server did not start within {START_TIMEOUT_S:g} s")
        if self._error is not None:
            raise ConfigError(f"[ui_bridge] cannot serve on {self.host}:{self.port}: {self._error} "
                              "(another program on that port? set [ui_bridge] port)")

    def submit(self, fn: Callable[..., Any], *args: Any) -> None:
        """Run `fn(*args)` in the server's loop (from any thread)."""
        self.loop.call_soon_threadsafe(fn, *args)

    def is_alive(self) -> bool:
        return self._thread.is_alive()

    def stop(self) -> None:
        if self._stopping is not None and self._thread.is_alive():
            self.loop.call_soon_threadsafe(self._stopping.set)
        self._thread.join(5.0)

    def _run(self) -> None:
        asyncio.set_event_loop(self.loop)
        try:
            self.loop.run_until_complete(self._serve())
        except Exception as exc:  # reported by start(), or logged below once serving
            self._error = exc
            if self._started.is_set() and self.bridge is not None:
                self.bridge.log.exception("the web server stopped")
        finally:
            self._started.set()
            self.loop.close()

    async def _serve(self) -> None:
        self._stopping = asyncio.Event()
        self.bridge = self._make_bridge()  # created in the loop: its lock and tasks belong to it
        runner = web.AppRunner(make_app(self.bridge, self.token, self.allowed_hosts), access_log=None, handle_signals=False)
        await runner.setup()
        try:
            await web.TCPSite(runner, self.host, self.port).start()
        except OSError as exc:
            self._error = exc
            await runner.cleanup()
            return
        self._started.set()
        ticker = asyncio.create_task(self._periodic())
        try:
            await self._stopping.wait()
        finally:
            ticker.cancel()
            for client in list(self.bridge.clients.values()):
                self.bridge.disconnect(client)
            await runner.cleanup()

    async def _periodic(self) -> None:
        """tick() at 10 Hz on a fixed schedule (the heartbeat rate), every_second() once a second."""
        assert self.bridge is not None
        due, n = self.loop.time(), 0
        while True:
            due = max(due + TICK_S, self.loop.time() - TICK_S)  # after a stall: resume, no burst
            await asyncio.sleep(max(0.0, due - self.loop.time()))
            n += 1
            try:
                self.bridge.tick()
                if n % round(1.0 / TICK_S) == 0:
                    self.bridge.every_second()
            except Exception:  # keep ticking: a lapse check skipped is a STOP not sent
                self.bridge.log.exception("periodic update failed")
