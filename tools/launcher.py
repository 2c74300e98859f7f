"""`hairbot up` (every service as its own process, with a live status table), `run` and `status`."""

from __future__ import annotations

import argparse
import collections
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import zenoh

from common import keys
from common.bus import BusSettings, RouterSettings, open_bus
from common.config import add_config_arguments, config_from_args
from common.errors import ConfigError, HairbotError
from common.messages import ServiceStats
from common.runtime import serve
from common.topics import TOPICS
from services import SERVICES, main_module
from tools.certs import ensure_certificates
from tools.dependency_groups import check_service, install_command, install_missing

STOP_TIMEOUT_S = 4.0  # SIGTERM, then SIGKILL: everything is down within 5 s of Ctrl-C
RERUN_PORT, RERUN_WEB_PORT = 9876, 9090


def register(subparsers: argparse._SubParsersAction) -> None:
    up = subparsers.add_parser("up", help="start every service on this machine with a live status table")
    add_config_arguments(up)
    up.add_argument("--rerun", nargs="+", metavar="MODE", default=["off"],
                    help="off | serve (web viewer on localhost) | save FILE.rrd | view (native viewer)")
    up.add_argument("--rerun-port", type=int, default=RERUN_PORT, help="the rerun gRPC server's port")
    up.add_argument("--services", default=",".join(SERVICES), help="comma-separated subset to start")
    up.add_argument("--start-timeout", type=float, default=90.0, help="seconds for every service to come up")
    up.add_argument("--no-install", action="store_true",
                    help="do not pip-install missing dependencies of the processes (the group \"all\")")
    up.add_argument("--log-dir", default=os.environ.get("HAIRBOT_LOG_DIR", str(Path.home() / ".local/state/hairbot/logs")))
    up.set_defaults(func=cmd_up)
    run = subparsers.add_parser("run", help="run one service (or the router) in the foreground")
    run.add_argument("service", choices=(*SERVICES, "router"))
    add_config_arguments(run)
    run.set_defaults(func=cmd_run)
    status = subparsers.add_parser("status", help="list live services from their liveliness tokens")
    add_config_arguments(status)
    status.add_argument("--timeout", type=float, default=1.0)
    status.set_defaults(func=cmd_status)


def cmd_run(args: argparse.Namespace) -> int:
    try:
        config = config_from_args(args)
    except ConfigError as exc:
        print(f"hairbot: {exc}", file=sys.stderr)
        return 2
    if args.service == "router":
        from common.router import serve_router

        return serve_router(config)
    try:
        check_service(args.service)
        module = main_module(args.service)
        return serve(args.service, module, config)
    except ConfigError as exc:
        print(f"hairbot run: {exc}", file=sys.stderr)
        return 2
    except ModuleNotFoundError as exc:  # a backend's own dependency (the simulator, a device's binding)
        print(f"hairbot run {args.service}: the Python module {exc.name!r} is not installed. The simulated backends "
              f"need {install_command('sim')}; a Kinect needs {install_command('kinect')}", file=sys.stderr)
        return 2


def cmd_status(args: argparse.Namespace) -> int:
    try:
        config = config_from_args(args)
        with open_bus(config.section("bus", BusSettings), "status", alive=False) as bus:
            alive = set(bus.alive_services(args.timeout))
    except HairbotError as exc:
        print(f"hairbot: {exc}", file=sys.stderr)
        return 1
    for name in SERVICES:
        print(f"{name:<14} {'up' if name in alive else 'down'}")
    for other in sorted(alive - set(SERVICES)):
        print(f"{other:<14} up (not a hairbot service)")
    return 0 if alive >= set(SERVICES) else 1


def _tcp_endpoint(endpoint: str) -> tuple[str, int]:
    """(host, port) of a tcp/ or tls/ endpoint (TLS runs over TCP: the port is what to wait for)."""
    proto, _, rest = endpoint.partition("/")
    host, _, port = rest.rpartition(":")
    if proto not in ("tcp", "tls") or not port.isdigit():
        raise ConfigError(f"[router] listen {endpoint!r}: `hairbot up` needs a tcp/HOST:PORT or tls/HOST:PORT endpoint")
    return host.strip("[]"), int(port)


def _listening(host: str, port: int) -> bool:
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as s:
        s.settimeout(0.2)
        return s.connect_ex((host, port)) == 0


def _wait_port(host: str, port: int, timeout: float, proc: subprocess.Popen) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as s:
            s.settimeout(0.2)
            if s.connect_ex((host, port)) == 0:
                return True
        time.sleep(0.05)
    return False


@dataclass
class Child:
    name: str
    proc: subprocess.Popen
    log_path: Path
    alive: bool = False
    stats: ServiceStats | None = None
    restarts: int = 0
    started_at: float = field(default_factory=time.monotonic)
    restart_at: float | None = None  # exited: started again at this time (monotonic s)

    def tail(self, lines: int = 12) -> str:
        try:
            return "".join(self.log_path.read_text(errors="replace").splitlines(keepends=True)[-lines:])
        except OSError:
            return ""


@dataclass
class Monitor:
    """What the launcher sees on the bus: liveliness, per-service stats and message rates per key."""

    prefix: str
    alive: set[str] = field(default_factory=set)
    stats: dict[str, ServiceStats] = field(default_factory=dict)
    arrivals: dict[str, collections.deque] = field(default_factory=lambda: collections.defaultdict(lambda: collections.deque(maxlen=300)))
    lock: threading.Lock = field(default_factory=threading.Lock)

    def on_liveliness(self, sample) -> None:
        name = keys.service_of_liveliness_key(str(sample.key_expr), self.prefix)
        with self.lock:
            (self.alive.add if sample.kind == zenoh.SampleKind.PUT else self.alive.discard)(name)

    def on_any(self, sample) -> None:
        topic = keys.topic_of(str(sample.key_expr), self.prefix)
        with self.lock:
            self.arrivals[topic].append(time.monotonic())
        if topic == "service/stats":
            try:
                s = ServiceStats.decode(sample.payload.to_bytes())
                with self.lock:
                    self.stats[s.service] = s
            except HairbotError:
                pass

    def rate(self, topic: str, window: float = 2.0) -> float:
        now = time.monotonic()
        with self.lock:
            n = sum(1 for t in self.arrivals.get(topic, ()) if now - t <= window)
        return n / window


def _rerun_command(mode: list[str], port: int) -> list[str] | None:
    base = ["rerun", "--bind", "127.0.0.1", "--port", str(port)]
    if mode[0] == "off":
        return None
    if mode[0] == "serve":
        return base + ["--serve-web", "--web-viewer-port", str(RERUN_WEB_PORT)]
    if mode[0] == "save" and len(mode) == 2:
        return base + ["--serve-grpc", "--save", str(_rrd_stream(Path(mode[1])))]
    if mode[0] == "view":
        return base
    raise ConfigError(f"--rerun {' '.join(mode)}: expected off, serve, save FILE.rrd or view")


def _rrd_stream(rrd: Path) -> Path:
    """Where rerun streams a `--rerun save` recording while the system runs: its `--save` file has
    no footer (`rerun rrd verify`: "Missing RRD footer") and one chunk per log call."""
    return rrd.with_name(rrd.name + ".stream")


def close_rrd(rrd: Path, timeout_s: float = 600.0) -> str:
    """Turn the rerun stream of `rrd` into `rrd` itself: compacted and with its footer, so that
    `rerun rrd verify` passes. The stream is removed once that worked, kept (and named) if not."""
    stream = _rrd_stream(rrd)
    if not stream.exists():
        return f"rerun: no recording was streamed to {stream}"
    try:
        done = subprocess.run(["rerun", "rrd", "optimize", str(stream), "-o", str(rrd)], capture_output=True, text=True,
                              timeout=timeout_s)
        ok = done.returncode == 0 and rrd.is_file()
        why = done.stderr.strip().splitlines()[-1:] if not ok else []
    except (OSError, subprocess.TimeoutExpired) as exc:
        ok, why = False, [str(exc)]
    if not ok:
        return (f"rerun: could not close {rrd} ({' '.join(why)}); the stream is in {stream}: "
                f"`rerun rrd optimize {stream} -o {rrd}` makes the file")
    size = stream.stat().st_size
    stream.unlink()
    return f"rerun: saved {rrd} ({rrd.stat().st_size / 1e6:.1f} MB, compacted from {size / 1e6:.1f} MB)"


RESTART_BACKOFF_S = (1.0, 2.0, 4.0, 8.0, 15.0, 30.0)  # after the n-th crash in a row
STEADY_S = 60.0  # a service up this long has its back-off forgotten


def restart_delay(restarts: int) -> float:
    """How long to wait before starting a crashed service again, after `restarts` crashes in a row."""
    return RESTART_BACKOFF_S[min(restarts, len(RESTART_BACKOFF_S) - 1)]


def _table(children: list[Child], monitor: Monitor) -> str:
    lines = [f"{'service':<14}{'state':<10}{'pid':>8}  {'restarts':>8}  publishes (msg/s)                dropped"]
    for c in children:
        code = c.proc.poll()
        state = f"exit {code}" if code is not None else ("up" if c.name in monitor.alive or c.name == "router" else "starting")
        outs = [t.name for t in TOPICS.values() if c.name in t.publishers and t.name != "service/stats"]
        rates = " ".join(f"{t}={monitor.rate(t):.0f}" for t in outs) or "-"
        st = monitor.stats.get(c.name)
        dropped = int(sum(st.dropped.values())) if st else 0
        lines.append(f"{c.name:<14}{state:<10}{c.proc.pid:>8}  {c.restarts:>8}  {rates:<32} {dropped}")
    return "\n".join(lines)


def _signal_group(p: subprocess.Popen, sig: int) -> None:
    """Each child leads its own process group: signal all of it (the `rerun` wrapper has a child)."""
    try:
        os.killpg(p.pid, sig)
    except ProcessLookupError:
        pass


def _stop_all(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is None:
            _signal_group(p, signal.SIGINT)  # as Ctrl-C: rerun finishes its .rrd on SIGINT
    deadline = time.monotonic() + STOP_TIMEOUT_S
    for p in procs:
        try:
            p.wait(max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            _signal_group(p, signal.SIGKILL)
            p.wait()


def cmd_up(args: argparse.Namespace) -> int:
    try:
        return _up(args)
    except HairbotError as exc:
        print(f"hairbot up: {exc}", file=sys.stderr)
        return 1


def _up(args: argparse.Namespace) -> int:
    config = config_from_args(args)
    config.check_sections({*SERVICES, "bus", "router", "log", "priority", "rerun", "sim", "safety"})
    names = [n for n in args.services.split(",") if n]
    unknown = sorted(set(names) - set(SERVICES))
    if unknown:
        raise ConfigError(f"--services: unknown {', '.join(unknown)}; services: {', '.join(SERVICES)}")
    if not args.no_install:
        install_missing("all")
    bus_settings = config.section("bus", BusSettings)
    host, port = _tcp_endpoint(config.section("router", RouterSettings).listen[0])
    log_dir = Path(args.log_dir)
    log_dir.mkdir(parents=True, exist_ok=True)
    cfg_args = (["--config", args.config] if args.config else []) + [a for o in args.overrides for a in ("--set", o)]
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):  # Ctrl-C, a service manager, a closed terminal
        signal.signal(sig, lambda *_: stop.set())

    def spawn(name: str, argv: list[str], again: bool = False) -> Child:
        path = log_dir / f"{name}.log"
        out = path.open("a" if again else "w")  # a restart keeps the log of the crash before it
        proc = subprocess.Popen(argv, stdout=out, stderr=subprocess.STDOUT, env=env, start_new_session=True)
        out.close()
        return Child(name, proc, path)

    support: list[Child] = []  # rerun and the router, stopped last
    children: list[Child] = []
    watched: list[Child] = []  # the router and the services once all are spawned
    try:
        rerun_cmd = _rerun_command(args.rerun, args.rerun_port)
        if rerun_cmd:
            if shutil.which("rerun") is None:
                raise ConfigError("--rerun needs the `rerun` command of rerun-sdk on PATH")
            from common.observe import disable_analytics

            disable_analytics()
            viewer = spawn("rerun", rerun_cmd)
            support.append(viewer)
            if not _wait_port("127.0.0.1", args.rerun_port, 15.0, viewer.proc):
                raise HairbotError(f"rerun did not start on port {args.rerun_port} (is another viewer running?):\n{viewer.tail()}")
            env.update(HAIRBOT__RERUN__MODE="connect", HAIRBOT__RERUN__URL=f"rerun+http://127.0.0.1:{args.rerun_port}/proxy",
                       HAIRBOT__RERUN__RECORDING_ID=str(uuid.uuid4()))
        if bus_settings.certs_dir:
            folder = Path(bus_settings.certs_dir).expanduser()
            if ensure_certificates(folder, [socket.gethostname()] if host in ("0.0.0.0", "::") else [host]):
                print(f"made this machine's bus certificates in {folder} (first start); other programs join with its "
                      "app.pem (docs/bus.md)")
        if _listening(host, port):  # services would join whatever listens there: never start beside it
            raise HairbotError(f"another program already listens on {host}:{port} (another `hairbot up`, or a Zenoh router?): "
                               "stop it, or give this system another port with --set router.listen and --set bus.connect")
        router = spawn("router", [sys.executable, "-m", "tools.cli", "run", "router", *cfg_args])
        support.append(router)
        if not _wait_port(host, port, 10.0, router.proc):
            raise HairbotError(f"the Zenoh router did not start on {host}:{port}:\n{router.tail()}")
        scheme = "tls" if bus_settings.certs_dir else "tcp"
        print(f"router on {scheme}/{host}:{port}; logs in {log_dir}")
        if rerun_cmd and args.rerun[0] == "serve":
            print(f"rerun web viewer: http://127.0.0.1:{RERUN_WEB_PORT}/?url=rerun%2Bhttp://127.0.0.1:{args.rerun_port}/proxy")
        for name in names:
            children.append(spawn(name, [sys.executable, "-m", "tools.cli", "run", name, *cfg_args]))
        if "ui_bridge" in names:
            ui = config.section("ui_bridge", main_module("ui_bridge").Settings)
            print(f"web page: http://{ui.host}:{ui.port}/")
        watched[:] = [router, *children]  # restarts replace entries here, so the finally below stops the live ones
        return _supervise(watched, bus_settings, args.start_timeout, stop, lambda c: spawn(c.name, c.proc.args, again=True))
    finally:
        _stop_all([c.proc for c in (watched[1:] if watched else children)])
        _stop_all([c.proc for c in reversed(support[:-1] + watched[:1] if watched else support)])
        if args.rerun[0] == "save" and len(args.rerun) == 2:  # however it stopped: Ctrl-C, SIGTERM, a failed start
            print(close_rrd(Path(args.rerun[1])), flush=True)


def _supervise(everything: list[Child], bus_settings: BusSettings, start_timeout: float, stop: threading.Event,
               respawn: Callable[[Child], Child]) -> int:
    """Watch the router and the services: a service that fails before all are up stops everything
    (a bad config says so at once); after that, whatever exits is started again with back-off
    (`restart_delay`), and the table shows it."""
    monitor = Monitor(bus_settings.prefix)
    with open_bus(bus_settings, "launcher", alive=False) as bus:
        bus.watch_liveliness(monitor.on_liveliness)
        bus.subscribe_raw(f"{bus_settings.prefix}/**" if bus_settings.prefix else "**", monitor.on_any)
        started = time.monotonic()
        all_up_reported = False
        tty = sys.stdout.isatty()
        last_print = 0.0
        while not stop.wait(0.5):
            router, children = everything[0], everything[1:]
            for c in children:
                if c.proc.poll() is not None and not all_up_reported:
                    print(f"hairbot up: {c.name} failed to start (exit {c.proc.returncode}):\n{c.tail()}", file=sys.stderr)
                    return 1
            if router.proc.poll() is not None and not all_up_reported:
                print(f"hairbot up: the router stopped (exit {router.proc.returncode}):\n{router.tail()}", file=sys.stderr)
                return 1
            if all_up_reported:
                _restart_crashed(everything, respawn)
            up = all(c.name in monitor.alive for c in children)
            if up and not all_up_reported:
                all_up_reported = True
                print(f"all {len(children)} services up after {time.monotonic() - started:.1f} s; Ctrl-C stops everything")
            if not up and not all_up_reported and time.monotonic() - started > start_timeout:
                late = [c.name for c in children if c.name not in monitor.alive]
                print(f"hairbot up: {', '.join(late)} not up after {start_timeout:.0f} s", file=sys.stderr)
                return 1
            now = time.monotonic()
            if tty:
                print("\x1b[H\x1b[J" + _table(everything, monitor), flush=True)
            elif now - last_print >= 10.0:
                print(_table(everything, monitor), flush=True)
                last_print = now
    print("stopping ...", flush=True)
    return 0


def _restart_crashed(everything: list[Child], respawn: Callable[[Child], Child]) -> None:
    now = time.monotonic()
    for i, c in enumerate(everything):
        if c.proc.poll() is None:
            if c.restarts and now - c.started_at > STEADY_S:
                c.restarts = 0  # steady again: the next crash waits the shortest time
            continue
        if c.restart_at is None:
            c.restart_at = now + restart_delay(c.restarts)
            print(f"hairbot up: {c.name} exited (code {c.proc.returncode}); starting it again in {c.restart_at - now:.0f} s "
                  f"(log {c.log_path}):\n{c.tail(6)}", file=sys.stderr, flush=True)
        elif now >= c.restart_at:
            fresh = respawn(c)
            fresh.restarts = c.restarts + 1
            everything[i] = fresh
            print(f"hairbot up: {c.name} started again (pid {fresh.proc.pid}, restart {fresh.restarts})", flush=True)
