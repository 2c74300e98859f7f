"""The examples/ programs work against a real router, using only zenoh and msgpack."""

from __future__ import annotations

import subprocess
import sys
import time

from common.bus import open_bus
from tests.common.samples import samples
from tests.conftest import REPO


def _example(name: str, endpoint: str, tmp_path) -> subprocess.Popen:
    script = tmp_path / name
    script.write_text((REPO / "examples" / name).read_text().replace("tcp/127.0.0.1:7447", endpoint))
    return subprocess.Popen([sys.executable, str(script)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def test_hair_mask_subscriber_prints_each_mask(bus_settings, tmp_path):
    proc = _example("hair_mask_subscriber.py", bus_settings.connect[0], tmp_path)
    mask = samples()["hair/mask"]
    with open_bus(bus_settings, "test", alive=False) as bus:
        pub = bus.publisher("hair/mask")
        deadline = time.monotonic() + 20
        while not pub.has_subscribers() and time.monotonic() < deadline:
            time.sleep(0.05)
        for _ in range(3):
            pub.put(mask)
            time.sleep(0.1)
    out, err = proc.communicate("\n", timeout=20)
    assert proc.returncode == 0, err
    assert f"frame {mask.frame_seq}: {mask.mask.mean():.1%} hair, {mask.face.mean():.1%} face, plane normal [ 0.  0. -1.]" in out


def test_arm_state_watcher_prints_status(bus_settings, tmp_path):
    proc = _example("watch_arm.py", bus_settings.connect[0], tmp_path)
    with open_bus(bus_settings, "test", alive=False) as bus:
        pub = bus.publisher("arm/state")
        deadline = time.monotonic() + 20
        while not pub.has_subscribers() and time.monotonic() < deadline:
            time.sleep(0.05)
        pub.put(samples()["arm/state"])
        time.sleep(0.3)
    out, err = proc.communicate("\n", timeout=20)
    assert proc.returncode == 0, err
    assert "moving    force  1.50 N  trajectory t1" in out
