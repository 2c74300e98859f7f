"""`hairbot bench system`: the whole system on this machine, as `hairbot up` runs it.

Starts `hairbot up` on the simulated default (its own router port and page port), waits
`--seconds`-long warm-up, then listens for `--seconds` more: the rate of every stream on the bus,
and for `hair/mask` the frame-to-mask latency (arrival here minus the mask's `frame_stamp_ns`,
the camera's stamp of the frame it was computed from) and the segmenter's own share of it
(`stamp_ns - frame_stamp_ns`). Targets (issue 4): hair/mask >= 20 Hz beside the 30 Hz camera,
frame-to-mask p95 <= 100 ms. Streams are counted raw (not decoded) so listening costs little.

`--head-tracking`: the simulated Kinect is mounted (`sim.camera_follows_head=false`), a head
reference is taken on a first run of the camera and the segmenter (`hairbot head-reference`'s
capture), and the system runs with `segmenter.head_reference` set and `safety.follow_head` on, so
the segmenter also tracks the head and publishes head/estimate on every mask (issue 22: the
estimate must leave the live rates met). Its rate and `ok` share are printed too.
"""

from __future__ import annotations

import argparse
import collections
import os
import tempfile
import threading
import time
from pathlib import Path

from benchmarks.cli import machine_speed_ms, percentiles_ms
from common.bus import BusSettings, open_bus
from common.messages import HairMask, HeadEstimate
from common.topics import TOPICS, QoS

WARMUP_S = 10.0  # the segmenter's first inferences and the camera's first frames are slow


def listen(settings: BusSettings, seconds: float) -> dict:
    """Per-stream counts and hair/mask latencies over `seconds` on a running system."""
    counts: collections.Counter = collections.Counter()
    heads = {"count": 0, "ok": 0}
    track_ms: list[float] = []
    latency_ms: list[float] = []
    own_ms: list[float] = []
    lock = threading.Lock()
    streams = [name for name, t in TOPICS.items() if t.qos is QoS.STREAM]
    with open_bus(settings, "bench_system", alive=False) as bus:

        def on_sample(sample, name: str) -> None:
            arrived = time.time_ns()
            if name == "hair/mask":
                mask = HairMask.decode(sample.payload.to_bytes())
                with lock:
                    latency_ms.append((arrived - mask.frame_stamp_ns) / 1e6)
                    own_ms.append((mask.stamp_ns - mask.frame_stamp_ns) / 1e6)
            elif name == "head/estimate":
                head = HeadEstimate.decode(sample.payload.to_bytes())
                with lock:
                    heads["count"] += 1
                    heads["ok"] += int(head.ok)
                    track_ms.append(head.track_ms)
            with lock:
                counts[name] += 1

        for name in streams:
            bus.subscribe_raw(bus.key(name), lambda s, n=name: on_sample(s, n))
        t0 = time.monotonic()
        time.sleep(seconds)
        with lock:
            elapsed = time.monotonic() - t0
            return {"rates_hz": {n: counts[n] / elapsed for n in streams}, "latency_ms": list(latency_ms),
                    "own_ms": list(own_ms), "seconds": elapsed, "head_count": heads["count"], "head_ok": heads["ok"],
                    "track_ms": list(track_ms)}


def bench_command(args: argparse.Namespace) -> dict:
    from benchmarks.page_driver import SystemUnderTest, head_tracking_sets

    seconds = max(5.0, float(getattr(args, "seconds", 5.0)))
    tracking = bool(getattr(args, "head_tracking", False))
    speed_ms = machine_speed_ms()  # before anything of hairbot runs
    with tempfile.TemporaryDirectory(prefix="hairbot-bench-system-") as tmp:
        sets: tuple[str, ...] = tuple(getattr(args, "set", None) or ())
        if tracking:
            sets += head_tracking_sets(Path(tmp))
        with SystemUnderTest(Path(tmp) / "logs", Path(tmp) / "ui.json", extra_sets=sets) as sut:
            time.sleep(WARMUP_S)
            got = listen(sut.bus_settings(), seconds)
    load = os.getloadavg()
    rows = [{"measure": f"{name} rate (Hz)", "value": hz} for name, hz in got["rates_hz"].items() if hz > 0]
    rows += [{"measure": "hair/mask: camera frame to mask here", **percentiles_ms(got["latency_ms"])},
             {"measure": "hair/mask: frame stamp to mask stamp (segmenter)", **percentiles_ms(got["own_ms"])}]
    if tracking:
        rows += [{"measure": "head/estimate: share ok", "value": got["head_ok"] / max(got["head_count"], 1)},
                 {"measure": "head/estimate: tracking's CPU time in the segmenter", **percentiles_ms(got["track_ms"])}]
    notes = [f"`hairbot up` on the simulated default, every service on this machine; {WARMUP_S:.0f} s warm-up, "
             f"{got['seconds']:.1f} s measured; no page open and no stroke running",
             "targets: hair/mask >= 20 Hz beside the 30 Hz camera; frame to mask p95 <= 100 ms",
             *(["head tracking on: the camera mounted, a head reference taken first, safety.follow_head on"] if tracking else []),
             *([f"settings: {', '.join(getattr(args, 'set', None) or ())}"] if getattr(args, "set", None) else []),
             f"load average at the end: {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} on {os.cpu_count()} CPUs",
             f"this machine's speed just before: a 3-million-step Python loop took {speed_ms:.0f} ms (compare runs alike in this)"]
    return {"rows": rows, "notes": notes}
