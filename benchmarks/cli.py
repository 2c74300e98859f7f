"""`hairbot bench NAME`: each benchmark prints a readable table, or one JSON object with --json."""

from __future__ import annotations

import argparse
import importlib
import json
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable

# name -> (module, function returning {"rows": [dict, ...], "notes": [str, ...]}); modules load lazily.
BENCHES: dict[str, tuple[str, str]] = {
    "bus": ("benchmarks.cli", "bench_bus"),
    "planner": ("benchmarks.planner", "bench_command"),
    "segmenter": ("benchmarks.segmenter", "bench_segmenter"),
    "trajectory": ("benchmarks.trajectory", "bench_command"),
    "arm": ("benchmarks.arm", "bench_command"),
    "ui": ("benchmarks.ui", "bench_command"),
    "system": ("benchmarks.system", "bench_command"),
    "strokes": ("benchmarks.strokes", "bench_command"),
    "session": ("benchmarks.session", "bench_command"),
    "restart": ("benchmarks.restart", "bench_command"),
    "region": ("benchmarks.region", "bench_command"),
}


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("bench", help="benchmarks that print a table (or --json)")
    p.add_argument("name", choices=sorted(BENCHES))
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--seconds", type=float, default=5.0, help="length of each timed run")
    p.add_argument("--runs", type=int, default=None, help="strokes: how many strokes to run (default 6); session: the session's most strokes (default 12); restart: kills of each process (default 2)")
    p.add_argument("--clicks", type=int, default=None, help="ui: clicks on the hair (default 24; more give a steadier p95); region: clicks inside and outside the region per view (default 20)")
    p.add_argument("--head-tracking", action="store_true",
                   help="system, strokes: the camera mounted, a head reference taken, follow_head on")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="system, strokes: a setting for `hairbot up` (repeatable), e.g. segmenter.weights=TAUGHT.pt")
    p.set_defaults(func=cmd_bench)


def cmd_bench(args: argparse.Namespace) -> int:
    module, func = BENCHES[args.name]
    fn: Callable[[argparse.Namespace], dict] = getattr(importlib.import_module(module), func)
    result = fn(args)
    print(json.dumps(result, indent=2) if args.json else format_table(result))
    return 0


def format_table(result: dict) -> str:
    rows = result["rows"]
    cols = list(dict.fromkeys(k for r in rows for k in r))
    cell = lambda v: f"{v:.2f}" if isinstance(v, float) else str(v)  # noqa: E731
    widths = {c: max(len(c), *(len(cell(r.get(c, ""))) for r in rows)) for c in cols}
    lines = ["  ".join(c.ljust(widths[c]) for c in cols), "  ".join("-" * widths[c] for c in cols)]
    lines += ["  ".join(cell(r.get(c, "")).ljust(widths[c]) for c in cols) for r in rows]
    return "\n".join(lines + [""] + result.get("notes", []))


def percentiles_ms(values: list[float]) -> dict:
    """n, p50, p95 and max of timings in ms, for a table row (NaN when there are none)."""
    import numpy as np

    if not values:
        return {"n": 0, "p50_ms": float("nan"), "p95_ms": float("nan"), "max_ms": float("nan")}
    v = np.asarray(values, dtype=float)
    return {"n": len(v), "p50_ms": float(np.percentile(v, 50)), "p95_ms": float(np.percentile(v, 95)),
            "max_ms": float(v.max())}


def machine_speed_ms(steps: int = 3_000_000, repeats: int = 3) -> float:
    """Best-of-`repeats` ms of a fixed pure-Python loop: how fast this machine ran just then. The
    project's 2-core machine's speed swung about 2x within an hour on 15 Dec (226-254 ms here at
    15:55 UTC), and every benchmark that shares its cores moved with it: compare runs whose figure
    is alike."""
    best = float("inf")
    for _ in range(repeats):
        began, total = time.perf_counter(), 0
        for i in range(steps):
            total += i * i
        best = min(best, time.perf_counter() - began)
    return best * 1e3


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def bench_bus(args: argparse.Namespace) -> dict:
    from benchmarks.bus import memcpy_baseline, run_case, synthetic_frame
    from tools.certs import make_certificates

    with tempfile.TemporaryDirectory(prefix="hairbot-bench-bus-") as certs:
        make_certificates(Path(certs), [])
        plain, tls = f"tcp/127.0.0.1:{free_port()}", f"tls/127.0.0.1:{free_port()}"
        routers = [subprocess.Popen([sys.executable, "-m", "tools.cli", "run", "router", "--set", f'router.listen=["{where}"]',
                                     *(["--set", f"bus.certs_dir={certs}"] if where == tls else [])],
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for where in (plain, tls)]
        try:
            time.sleep(1.5)
            rows = []
            for where, tls_certs in ((plain, ""), (tls, certs)):  # the frames cross the link itself without SHM, as between machines
                rows += [run_case(where, 30.0, args.seconds, False, certs_dir=tls_certs),
                         run_case(where, 30.0, args.seconds, False, shm_pool_mb=0, certs_dir=tls_certs),
                         run_case(where, 30.0, args.seconds, True, certs_dir=tls_certs),
                         run_case(where, 0.0, min(args.seconds, 3.0), False, certs_dir=tls_certs)]
        finally:
            for router in routers:
                router.terminate()
                router.wait(5)
    raw = len(synthetic_frame(0).encode())
    base = memcpy_baseline(raw)
    notes = [f"payload {raw} bytes raw; memcpy of it: {base['memcpy_ms']:.3f} ms ({base['memcpy_frames_per_s']:.0f} frames/s), the physical limit",
             "latency: publisher stamp to decoded message in the subscriber, through the local Zenoh router (client-router-client)",
             "TLS: the same through a router with TLS, mutual authentication and access control (`[bus] certs_dir`, hairbot certs)"]
    return {"rows": rows, "notes": notes, "memcpy": base}
