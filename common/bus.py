"""Typed publish/subscribe over one Zenoh session per process.

`open_bus(settings, service)` is a context manager giving a `Bus`: typed publishers that stamp
`seq` and apply the topic's QoS, an `Inbox` that collects subscriptions (latest-only slots for
STREAM topics, ordered queues for commands) and decodes in the caller's thread, queryables, and
liveliness. Zenoh callbacks only store bytes and wake the inbox: no work happens in them.
"""

from __future__ import annotations

import collections
import contextlib
import json
import logging
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator

import zenoh

from common import keys
from common.errors import ConfigError, HairbotError, MessageError
from common.topics import QoS, Topic, topic
from common.wire import Message, spec

log = logging.getLogger("hairbot.bus")

_PRIORITY = {QoS.STREAM: zenoh.Priority.DATA, QoS.COMMAND: zenoh.Priority.INTERACTIVE_HIGH, QoS.STOP: zenoh.Priority.REAL_TIME}
DEFAULT_CERTS_DIR = "~/.local/state/hairbot/certs"  # this machine's own authority, made by `hairbot up`
COMMAND_QUEUE = 1024  # commands are small and rare; a backlog this long means a stuck consumer


@dataclass(kw_only=True)
class BusSettings:
    """[bus]: how this process joins the Zenoh network."""

    mode: str = spec("client", choices=("client", "peer"), doc="client of a router (the default topology), or peer")
    connect: list[str] = spec(lambda: ["tls/127.0.0.1:7447"], doc="router endpoints")
    listen: list[str] = spec(list, doc="endpoints to listen on (peer mode)")
    prefix: str = spec("", max_len=200, doc="namespace for every key, one per robot, e.g. lab/jaco1")
    shm_pool_mb: int = spec(64, lo=0, hi=4096, doc="shared-memory pool for local RGB-D frames (~40 of them); 0 disables SHM")
    compress_images: bool = spec(False, doc="JPEG/PNG frames and masks, for links between machines")
    connect_timeout_s: float = spec(10.0, lo=0, hi=600, doc="how long to wait for the router at start")
    zenoh_config: str = spec("", doc="optional Zenoh JSON5 file applied before these settings")
    certs_dir: str = spec(DEFAULT_CERTS_DIR, doc="a folder from `hairbot certs` (`hairbot up` makes the default one on its "
                          "first start): join over TLS (tls/ endpoints) with mutual authentication, as `identity`, under "
                          "the router's access control; empty: plain TCP (tcp/ endpoints), no authentication")
    identity: str = spec("", max_len=64, doc="the certificate this process presents (certs_dir/NAME.pem); default: its role "
                         "(the service's name, `replay`, or `client` for hairbot's terminal commands)")

    def __post_init__(self) -> None:
        keys.validate_prefix(self.prefix)


@dataclass(kw_only=True)
class RouterSettings:
    """[router]: the Zenoh router `hairbot up` starts on this machine."""

    listen: list[str] = spec(lambda: ["tls/127.0.0.1:7447"], doc="where the router listens; other apps connect here")


def identity_of(process: str) -> str:
    """The certificate a process presents by default: a service's or replay's own, else the
    terminal client's (hairbot stroke, status, record, head-reference, the launcher)."""
    from common.access_control import CLIENT, ROLES

    return process if process in ROLES else CLIENT


def tls_config(settings: BusSettings, identity: str, serving: bool) -> dict:
    """The Zenoh TLS link section for this process: the project's CA, its own certificate and key
    (as the router's listening side when `serving`), mutual authentication."""
    folder = Path(settings.certs_dir).expanduser()
    cert, key_file, ca = folder / f"{identity}.pem", folder / f"{identity}-key.pem", folder / "ca.pem"
    for path in (ca, cert, key_file):
        if not path.is_file():
            first = " (or start `hairbot up` once: it makes this default folder)" if settings.certs_dir == DEFAULT_CERTS_DIR else ""
            raise ConfigError(f"[bus] certs_dir {settings.certs_dir!r} has no {path.name}: make the certificates with "
                              f"`hairbot certs {settings.certs_dir}`{first} (identity {identity!r})")
    side = "listen" if serving else "connect"
    return {"root_ca_certificate": str(ca), f"{side}_certificate": str(cert), f"{side}_private_key": str(key_file),
            "enable_mtls": True}


def zenoh_config(settings: BusSettings, *, mode: str | None = None, listen: list[str] | None = None,
                 connect: list[str] | None = None, identity: str = "", access_control: dict | None = None) -> zenoh.Config:
    """identity: the role this process presents with certs_dir set (a router serves as "router");
    access_control: the router's rules (common.access_control)."""
    if settings.zenoh_config:
        try:
            conf = zenoh.Config.from_file(settings.zenoh_config)
        except Exception as exc:
            raise ConfigError(f"[bus] zenoh_config {settings.zenoh_config!r}: {exc}") from None
    else:
        conf = zenoh.Config()
    values = {
        "mode": mode or settings.mode,
        "connect/endpoints": settings.connect if connect is None else connect,
        "connect/timeout_ms": int(settings.connect_timeout_s * 1000),
        "listen/endpoints": settings.listen if listen is None else listen,
        "scouting/multicast/enabled": False,  # containers have no multicast; endpoints are explicit
        "transport/shared_memory/enabled": settings.shm_pool_mb > 0,
    }
    if settings.shm_pool_mb > 0:
        values["transport/shared_memory/transport_optimization/pool_size"] = settings.shm_pool_mb * 1024 * 1024
    endpoints = [*values["connect/endpoints"], *values["listen/endpoints"]]
    if settings.certs_dir:
        plain = [e for e in endpoints if not e.startswith("tls/")]
        if plain:
            raise ConfigError(f"[bus] certs_dir is set, so every endpoint must be tls/HOST:PORT; not {', '.join(plain)} "
                              '(for the plain, unauthenticated bus also set certs_dir = "")')
        serving = values["mode"] == "router"
        values["transport/link/tls"] = tls_config(settings, settings.identity or ("router" if serving else identity), serving)
    elif secure := [e for e in endpoints if e.startswith("tls/")]:
        raise ConfigError(f"{', '.join(secure)} needs the certificates of [bus] certs_dir (empty here); for the plain, "
                          "unauthenticated bus use tcp/ endpoints in [bus] connect and [router] listen")
    if access_control is not None:
        values["access_control"] = access_control
    for path, value in values.items():
        conf.insert_json5(path, json.dumps(value))
    return conf


@dataclass
class Counters:
    received: collections.Counter = field(default_factory=collections.Counter)
    dropped: collections.Counter = field(default_factory=collections.Counter)
    published: collections.Counter = field(default_factory=collections.Counter)


class RateLimitedLog:
    """Logs a repeated warning at most once per `period_s` per key, saying how many were suppressed."""

    def __init__(self, logger: logging.Logger, period_s: float = 5.0):
        self._log, self._period, self._last, self._suppressed = logger, period_s, {}, collections.Counter()

    def warning(self, key: str, text: str) -> None:
        now = time.monotonic()
        if now - self._last.get(key, -1e9) >= self._period:
            extra = f" ({self._suppressed[key]} more suppressed)" if self._suppressed[key] else ""
            self._log.warning("%s%s", text, extra)
            self._last[key], self._suppressed[key] = now, 0
        else:
            self._suppressed[key] += 1


@dataclass
class Received:
    topic: str
    message: Message
    query: zenoh.Query | None = None  # set when the message came as a query: answer with Bus.reply


class Inbox:
    """Subscriptions feeding one consumer thread. STOP topics are served first, then commands, then streams."""

    def __init__(self, counters: Counters, bad_log: RateLimitedLog, check: Callable[[Topic, Message], None] | None = None):
        self._check = check  # raises MessageError for a message that must not be taken (an unsigned command)
        self._cond = threading.Condition()
        self._queues: dict[str, collections.deque] = {}
        self._topics: dict[str, Topic] = {}
        self._order: list[str] = []
        self._counters, self._bad_log = counters, bad_log

    def _add(self, t: Topic, keep: int = 1) -> Callable[[zenoh.Sample], None]:
        self._queues[t.name] = collections.deque(maxlen=keep if t.qos is QoS.STREAM else COMMAND_QUEUE)
        self._topics[t.name] = t
        rank = {QoS.STOP: 0, QoS.COMMAND: 1, QoS.STREAM: 2}
        self._order = sorted(self._queues, key=lambda n: rank[self._topics[n].qos])

        def on_sample(sample: zenoh.Sample, name: str = t.name) -> None:
            self._push(name, sample.payload.to_bytes(), None)

        return on_sample

    def _add_query(self, t: Topic) -> Callable[[zenoh.Query], None]:
        if t.name not in self._queues:
            self._add(t)

        def on_query(query: zenoh.Query, name: str = t.name) -> None:
            self._push(name, query.payload.to_bytes() if query.payload is not None else b"", query)

        return on_query

    def _push(self, name: str, data: bytes, query: zenoh.Query | None) -> None:
        with self._cond:
            self._queues[name].append((data, query))
            self._cond.notify_all()

    def _decode(self, name: str, payload: bytes) -> Message:
        t = self._topics[name]
        message = t.message.decode(payload)
        if self._check is not None:
            self._check(t, message)
        return message

    def get(self, timeout: float | None = None) -> Received | None:
        """The next valid message, or None after `timeout` seconds. Malformed payloads are counted, logged and skipped."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            with self._cond:
                name = next((n for n in self._order if self._queues[n]), None)
                while name is None:
                    remaining = None if deadline is None else deadline - time.monotonic()
                    if remaining is not None and remaining <= 0:
                        return None
                    self._cond.wait(remaining)
                    name = next((n for n in self._order if self._queues[n]), None)
                payload, query = self._queues[name].popleft()
            self._counters.received[name] += 1
            try:
                return Received(name, self._decode(name, payload), query)
            except MessageError as exc:
                self._counters.dropped[name] += 1
                self._bad_log.warning(name, f"dropped malformed message on {name}: {exc}")
                if query is not None:
                    query.reply_err(f"malformed {self._topics[name].message.__name__}: {exc}".encode())
                    query.drop()

    def commands_waiting(self) -> bool:
        """Whether a STOP or COMMAND message is waiting (streams keep coming: they never make a consumer busy)."""
        with self._cond:
            return any(self._queues[n] and self._topics[n].qos is not QoS.STREAM for n in self._order)

    def drain(self, name: str) -> list[Message]:
        """Every valid message waiting on one topic, oldest first (for control loops that poll)."""
        out = []
        with self._cond:
            payloads = list(self._queues[name])
            self._queues[name].clear()
        for payload, _query in payloads:
            self._counters.received[name] += 1
            try:
                out.append(self._decode(name, payload))
            except MessageError as exc:
                self._counters.dropped[name] += 1
                self._bad_log.warning(name, f"dropped malformed message on {name}: {exc}")
        return out


class Publisher:
    """A typed publisher: sets `seq`, encodes with the topic's QoS, and feeds observers (rerun)."""

    def __init__(self, bus: Bus, t: Topic):
        self.topic, self._bus, self._seq = t, bus, 0
        self._signer = bus.signer() if t.signed else None
        self._pub = bus.raw_publisher(t.name)

    def put(self, message: Message) -> bytes:
        if not isinstance(message, self.topic.message):
            raise TypeError(f"{self.topic.name} carries {self.topic.message.__name__}, not {type(message).__name__}")
        message.seq = self._seq
        self._seq += 1
        if self._signer is not None:
            message.signature = self._signer.sign(message)
        payload = message.encode(compress=self._bus.settings.compress_images)
        self._pub.put(payload)
        self._bus.counters.published[self.topic.name] += 1
        for observer in self._bus.observers:
            observer(self.topic.name, message)
        return payload

    def has_subscribers(self) -> bool:
        return bool(self._pub.matching_status.matching)


class Bus:
    def __init__(self, session: zenoh.Session, settings: BusSettings, service: str):
        self.session, self.settings, self.service = session, settings, service
        self.counters = Counters()
        self.bad_log = RateLimitedLog(logging.getLogger(f"hairbot.{service}"))
        self.observers: list[Callable[[str, Message], None]] = []
        self._keep: list[object] = []  # declared entities live as long as the bus
        self.identity = settings.identity or identity_of(service)  # the role whose certificate it presents
        self._routers: set[str] = set()
        self.router_lost_at: float | None = None  # monotonic time this client lost its last router; None while joined
        self._signer, self._verifier = None, None

    def signer(self):
        """This process's role key, for the topics it publishes that are signed (None on the plain bus)."""
        if self._signer is None and self.settings.certs_dir:
            from common.signing import Signer

            self._signer = Signer(self.settings.certs_dir, self.identity)
        return self._signer

    def key(self, name: str) -> str:
        return keys.key(name, self.settings.prefix)

    def close(self) -> None:
        for entity in reversed(self._keep):
            with contextlib.suppress(Exception):  # the session is closing anyway
                entity.undeclare()
        self._keep.clear()

    def raw_publisher(self, name: str, *, lossless: bool = False) -> zenoh.Publisher:
        """A Zenoh publisher of already-encoded payloads on a topic, with that topic's QoS.

        `lossless` makes even a stream reliable and blocking: a replay reproduces every recorded
        frame rather than dropping some when the machine is busy (live cameras still drop)."""
        t = topic(name)
        reliable = lossless or t.qos is not QoS.STREAM
        pub = self.session.declare_publisher(
            self.key(name), encoding=zenoh.Encoding.APPLICATION_OCTET_STREAM,
            congestion_control=zenoh.CongestionControl.BLOCK if reliable else zenoh.CongestionControl.DROP,
            # express: sent at once, never held back to batch; a frame is a batch of its own anyway
            # (p50 3.0 -> 2.4 ms in `hairbot bench bus`, docs/benchmarks.md).
            priority=_PRIORITY[t.qos], express=True,
            reliability=zenoh.Reliability.RELIABLE if reliable else zenoh.Reliability.BEST_EFFORT,
        )
        self._keep.append(pub)
        return pub

    def subscribe_raw(self, key_expr: str, callback: Callable[[zenoh.Sample], None]) -> None:
        """Raw samples on any key expression (recorder, launcher); `callback` runs in a Zenoh thread."""
        self._keep.append(self.session.declare_subscriber(key_expr, callback))

    def watch_liveliness(self, callback: Callable[[zenoh.Sample], None]) -> None:
        """PUT/DELETE samples as services come and go, starting with those already up."""
        self._keep.append(self.session.liveliness().declare_subscriber(
            keys.liveliness_pattern(self.settings.prefix), callback, history=True))

    def watch_router(self) -> None:
        """Say at once when this client loses its router, and when it is back. A router that stops
        closes its links and Zenoh reports it within milliseconds; a cut cable only after the
        link's lease (about 10 s): the arm's own watchdog covers that case."""
        def on_transport(event) -> None:
            if str(event.transport.whatami) != str(zenoh.WhatAmI.ROUTER):
                return
            zid = str(event.transport.zid)
            if event.kind == zenoh.SampleKind.PUT:
                if self.router_lost_at is not None:
                    log.warning("%s: joined the router again after %.1f s", self.service, time.monotonic() - self.router_lost_at)
                self._routers.add(zid)
                self.router_lost_at = None
                return
            self._routers.discard(zid)
            if not self._routers and self.router_lost_at is None:
                self.router_lost_at = time.monotonic()
                log.warning("%s: lost the router (%s): nothing is sent or received until it is back; Zenoh keeps "
                            "trying to join it. Is it running (`hairbot up` shows it in its table)?",
                            self.service, ", ".join(self.settings.connect))

        self._keep.append(self.session.info.declare_transport_events_listener(on_transport, history=True))

    def publisher(self, name: str) -> Publisher:
        return Publisher(self, topic(name))

    def inbox(self, *names: str, keep: dict[str, int] | None = None) -> Inbox:
        """With certificates, messages of signed topics not signed by one of the topic's publishers
        are dropped (common/signing.py); the certificates of those publishers are loaded here.
        `keep`: streams of which to hold the newest N rather than the newest one."""
        check = None
        if self.settings.certs_dir and any(topic(n).signed for n in names):
            from common.access_control import publishers
            from common.signing import Verifier

            verifier = self._verifier = self._verifier or Verifier(self.settings.certs_dir)
            signers = {name: publishers(name) for name in names if topic(name).signed}
            for roles in signers.values():
                verifier.preload(roles)

            def check(t: Topic, message: Message) -> None:
                if t.name in signers:
                    verifier.signer_of(message, signers[t.name])
        inbox = Inbox(self.counters, self.bad_log, check)
        for name in names:
            self._keep.append(self.session.declare_subscriber(self.key(name), inbox._add(topic(name), (keep or {}).get(name, 1))))
        return inbox

    def serve_queries(self, name: str, inbox: Inbox) -> None:
        """Also take topic `name`'s messages as Zenoh queries on the same key; they reach `inbox`
        with `.query` set, to be answered with `reply`."""
        self._keep.append(self.session.declare_queryable(self.key(name), inbox._add_query(topic(name))))

    def reply(self, query: zenoh.Query, message: Message) -> None:
        query.reply(query.key_expr, message.encode(compress=self.settings.compress_images))
        query.drop()

    def request(self, name: str, message: Message, reply_type: type[Message], timeout: float = 5.0) -> Message:
        """Send `message` as a query on topic `name` and decode the first reply as `reply_type`; a
        lost router ends the wait at once."""
        replies: collections.deque = collections.deque()
        finished = threading.Event()

        def on_reply(reply) -> None:
            replies.append(reply)
            finished.set()

        began = time.monotonic()
        self.session.get(self.key(name), zenoh.handlers.Callback(on_reply, finished.set), payload=message.encode(),
                         timeout=timeout)
        while not finished.wait(0.1) and self.router_lost_at is None:
            pass
        if not replies and self.settings.mode == "client" and not list(self.session.info.routers_zid()):
            raise HairbotError(f"no answer on {name}: this process lost the router; is it running (`hairbot up` "
                               "shows it in its table)?")
        if replies:
            reply = replies[0]
            if reply.ok is not None:
                return reply_type.decode(reply.ok.payload.to_bytes())
            raise MessageError(f"{name}: the service answered with an error: {reply.err.payload.to_string()}")
        raise TimeoutError(f"no answer on {name} (after {time.monotonic() - began:.1f} s of at most {timeout:.0f} s): "
                           "is the service running (`hairbot status`)?")

    def declare_alive(self) -> None:
        self._keep.append(self.session.liveliness().declare_token(keys.liveliness_key(self.service, self.settings.prefix)))

    def alive_services(self, timeout: float = 1.0) -> list[str]:
        found = []
        for reply in self.session.liveliness().get(keys.liveliness_pattern(self.settings.prefix), timeout=timeout):
            if reply.ok is not None:
                found.append(keys.service_of_liveliness_key(str(reply.ok.key_expr), self.settings.prefix))
        return sorted(found)


@contextlib.contextmanager
def open_bus(settings: BusSettings, service: str, *, alive: bool = True) -> Iterator[Bus]:
    """Open this process's Zenoh session; closed on exit from the block (never left to finalizers)."""
    try:
        session = zenoh.open(zenoh_config(settings, identity=settings.identity or identity_of(service)))
    except zenoh.ZError as exc:
        where = ", ".join(settings.connect) or "(no endpoints)"
        tls = (" With [bus] certs_dir: is the router listening on TLS, and are this process's certificate and the "
               "router's from the same `hairbot certs` folder?") if settings.certs_dir else ""
        raise ConfigError(
            f"cannot join the bus at {where}: {exc}. Start the router first (`hairbot up` starts it; "
            f"`hairbot run router` alone), or point [bus] connect at a running one.{tls}"
        ) from None
    bus = Bus(session, settings, service)
    try:
        if settings.mode == "client":
            bus.watch_router()
        if alive:
            bus.declare_alive()
        yield bus
    finally:
        bus.close()
        session.close()
