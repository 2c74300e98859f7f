"""The system benchmark's listener measures rates and frame-to-mask latency on a real bus."""

from __future__ import annotations

import threading
import time

import pytest

from benchmarks.system import listen
from common.bus import open_bus
from tests.common.samples import samples
from tests.conftest import REPO

AGE_MS = 40.0  # how old the frame is when its mask is published


def test_listener_measures_the_mask_rate_and_its_age(bus_settings):
    mask = samples()["hair/mask"]
    stop = threading.Event()
    with open_bus(bus_settings, "test", alive=False) as bus:
        pub = bus.publisher("hair/mask")

        def publish() -> None:
            while not stop.is_set():
                mask.frame_stamp_ns = time.time_ns() - int(AGE_MS * 1e6)
                mask.stamp_ns = mask.frame_stamp_ns + 5_000_000
                pub.put(mask)
                time.sleep(0.05)

        thread = threading.Thread(target=publish, daemon=True)
        thread.start()
        try:
            got = listen(bus_settings, 3.0)
        finally:
            stop.set()
            thread.join(2)
    assert 14 < got["rates_hz"]["hair/mask"] <= 21  # 20 Hz less the publisher's own time
    assert got["rates_hz"]["camera/rgbd"] == 0
    assert len(got["latency_ms"]) > 40
    assert min(got["latency_ms"]) >= AGE_MS
    assert sorted(got["latency_ms"])[len(got["latency_ms"]) // 2] < AGE_MS + 30
    assert got["own_ms"] == pytest.approx([5.0] * len(got["own_ms"]))


def test_the_machine_speed_probe_reports_its_fastest_run_in_ms(monkeypatch):
    # A fake clock: the wall time of a shared 2-core machine swings 2x (CI failed on a real one).
    import benchmarks.cli as bench_cli

    ticks = iter([0.0, 0.030, 1.0, 1.012, 2.0, 2.020])
    monkeypatch.setattr(bench_cli.time, "perf_counter", lambda: next(ticks))
    assert bench_cli.machine_speed_ms(1000, repeats=3) == pytest.approx(12.0)


def test_the_machine_speed_probe_times_a_real_loop():
    from benchmarks.cli import machine_speed_ms

    short, long = machine_speed_ms(100_000, repeats=5), machine_speed_ms(1_600_000, repeats=5)
    assert 0 < short < long, (short, long)  # sixteen times the steps: longer however noisy the machine


def test_the_page_driver_starts_the_system_from_this_checkout():
    from benchmarks.page_driver import REPO as DRIVER_REPO

    assert DRIVER_REPO == REPO and (DRIVER_REPO / "pyproject.toml").is_file()
