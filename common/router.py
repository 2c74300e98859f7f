"""The Zenoh router of one machine: every service connects to it as a client, and so can other apps.

`hairbot up` starts it first; `hairbot run router` runs it alone. In docker-compose the official
eclipse/zenoh router image plays this part with the same endpoint.
"""

from __future__ import annotations

import logging
import signal
import threading

import zenoh

from common.access_control import acl_config
from common.bus import BusSettings, RouterSettings, zenoh_config
from common.config import Config
from common.errors import ConfigError
from common.runtime import LogSettings, setup_logging


def serve_router(config: Config) -> int:
    log = setup_logging("router", config.section("log", LogSettings))
    try:
        router = config.section("router", RouterSettings)
        bus = config.section("bus", BusSettings)
    except ConfigError as exc:
        log.error("bad config: %s", exc)
        return 2
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        rules = acl_config(bus.prefix) if bus.certs_dir else None  # who may publish what: only with identities to tell
        session = zenoh.open(zenoh_config(bus, mode="router", listen=router.listen, connect=[], access_control=rules))
    except zenoh.ZError as exc:
        log.error("cannot listen on %s: %s (is another router already running there?)", ", ".join(router.listen), exc)
        return 1
    with session:
        log.info("zenoh router listening on %s%s", ", ".join(router.listen),
                 " (TLS, mutual authentication, access control)" if bus.certs_dir else "")
        stop.wait()
    logging.getLogger("hairbot.router").info("stopped")
    return 0
