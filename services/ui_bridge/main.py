"""ui_bridge: the web page where a person picks a start point, reviews and accepts each stroke, and can always STOP.

The bus side is this thread: it takes the bus's messages (latest-only frames, masks and arm states;
every path, preview and arm event) and hands them to the Bridge in the web server's loop. The page
side, the stroke's state and every publish live there (see bridge.py, stroke_session.py).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import zenoh

from common import keys
from common.errors import HairbotError
from common.jaco.safety_settings import SafetySettings
from common.runtime import ServiceContext
from common.wire import spec
from services.ui_bridge.bind_policy import bind_refusal
from services.ui_bridge.bridge import Bridge
from services.ui_bridge.settings_store import SettingsStore, default_settings_path
from services.ui_bridge.stroke_session import SessionTiming
from services.ui_bridge.web_server import WebServer

INPUTS = ("camera/rgbd", "hair/mask", "head/estimate", "path/candidate", "arm/trajectory", "arm/state", "arm/event",
          "teach/state", "teach/frame", "session/state", "path/region")
OUTPUTS = ("path/request", "session/request", "arm/decision", "arm/stop", "ui/heartbeat", "ui/settings", "teach/request")


@dataclass(kw_only=True)
class Settings:
    """[ui_bridge]: where the page is served, who may open it, and where the user's settings are kept."""

    host: str = spec("127.0.0.1", max_len=255, doc="address to serve on; anything but loopback needs a token")
    port: int = spec(8080, lo=1, hi=65535)
    token: str = spec("", max_len=256, doc="access token (>= 16 characters); required off loopback, then asked of every page")
    allowed_hosts: list[str] = spec(list, doc="names the page answers to without a token, besides localhost, 127.0.0.1 and ::1 "
                                    "(the Host header is checked: a site rebinding its name to this machine is refused)")
    settings_file: str = spec("", doc="the user's force, speed and path method (JSON); default ~/.config/hairbot/ui_settings.json")
    mask_max_age_s: float = spec(0.5, lo=0.0, hi=5.0, doc="a hair mask older than its frame by more than this is not shown")
    hold_view_s: float = spec(0.3, lo=0.0, hi=2.0, doc="after a pick the live view pauses until its answer, at most this long (0: never), so planning gets the cores")
    plan_timeout_s: float = spec(3.0, lo=0.1, hi=60, doc="how long to wait for the planner's path")
    preview_timeout_s: float = spec(5.0, lo=0.1, hi=60, doc="how long to wait for the trajectory preview after the path")
    start_timeout_s: float = spec(3.0, lo=0.1, hi=60, doc="how long after Accept the arm has to report the stroke started")

    def __post_init__(self) -> None:
        refusal = bind_refusal(self.host, self.token)
        if refusal:
            raise ValueError(refusal)


def run(ctx: ServiceContext) -> None:
    s: Settings = ctx.settings
    publishers = {name: ctx.bus.publisher(name) for name in OUTPUTS}
    store = SettingsStore(Path(s.settings_file).expanduser() if s.settings_file else default_settings_path())
    timing = SessionTiming(s.plan_timeout_s, s.preview_timeout_s, s.start_timeout_s)
    head = tuple(ctx.config.section("safety", SafetySettings).head_centre)
    server = WebServer(lambda: Bridge(lambda topic, msg: publishers[topic].put(msg), store, ctx.log, timing,
                                      s.mask_max_age_s, s.hold_view_s, head_centre_m=head), s.host, s.port, s.token,
                       tuple(s.allowed_hosts))
    server.start()
    bridge = server.bridge
    assert bridge is not None
    ctx.log.info("page on http://%s:%d/ (settings in %s)", s.host if ":" not in s.host else f"[{s.host}]", s.port, store.path)

    def on_liveliness(sample) -> None:  # a Zenoh thread: hand over, do nothing else here
        name = keys.service_of_liveliness_key(str(sample.key_expr), ctx.bus.settings.prefix)
        server.submit(bridge.on_liveliness, name, sample.kind == zenoh.SampleKind.PUT)

    inbox = ctx.bus.inbox(*INPUTS)
    ctx.bus.watch_liveliness(on_liveliness)
    try:
        while ctx.running():
            if not server.is_alive():  # the page is gone: say so and exit, rather than look alive
                raise HairbotError("the web server stopped unexpectedly (see the log above)")
            got = inbox.get(timeout=0.1)
            if got is not None:
                server.submit(bridge.on_bus, got.topic, got.message)
    finally:
        server.stop()
