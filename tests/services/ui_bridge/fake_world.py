"""The rest of the system, played by the test over a real router: camera frames with hair masks
(page_driver.SyntheticCamera), liveliness tokens of the other services, and a recorder of
everything the bridge publishes."""

from __future__ import annotations

import threading
import time
from typing import Self

from benchmarks.page_driver import SyntheticCamera
from common import keys
from common.bus import BusSettings, open_bus

W, H, HAIR = SyntheticCamera.W, SyntheticCamera.H, SyntheticCamera.HAIR  # HAIR: rows, columns
ON_HAIR, OFF_HAIR = (320.0, 240.0), (40.0, 40.0)
OTHERS = ("camera_kinect", "segmenter", "planner", "trajectory", "arm_jaco")
BRIDGE_OUTPUTS = ("path/request", "arm/decision", "arm/stop", "ui/heartbeat", "ui/settings")


class FakeWorld:
    """Publishes frames and masks at `rate_hz`; `record` holds (monotonic s, topic, message) of the bridge's outputs."""

    def __init__(self, settings: BusSettings, rate_hz: float = 15.0):
        self._settings, self._rate_hz = settings, rate_hz
        self.record: list[tuple[float, str, object]] = []
        self._stop = threading.Event()
        self._tokens: dict[str, object] = {}

    def __enter__(self) -> Self:
        self._cm = open_bus(self._settings, "fake_world", alive=False)
        self.bus = self._cm.__enter__()
        for name in OTHERS:
            self.up(name)
        self._inbox = self.bus.inbox(*BRIDGE_OUTPUTS)
        self._camera = SyntheticCamera(self.bus, self._rate_hz).__enter__()
        self._thread = threading.Thread(target=self._listen, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._camera.__exit__(*exc)
        self._thread.join(2)
        self._cm.__exit__(*exc)

    def up(self, service: str) -> None:
        self._tokens[service] = self.bus.session.liveliness().declare_token(keys.liveliness_key(service, self._settings.prefix))

    def down(self, service: str) -> None:
        self._tokens.pop(service).undeclare()

    def publish(self, topic: str, message) -> None:
        self.bus.publisher(topic).put(message)

    def wait_for(self, topic: str, predicate=lambda m: True, timeout: float = 5.0, since: float = 0.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for t, name, msg in list(self.record):
                if name == topic and t >= since and predicate(msg):
                    return msg
            time.sleep(0.02)
        raise AssertionError(f"no {topic} within {timeout} s; got {[n for _, n, _ in self.record][-20:]}")

    def of(self, topic: str, since: float = 0.0) -> list:
        return [(t, m) for t, n, m in list(self.record) if n == topic and t >= since]

    def _listen(self) -> None:
        while not self._stop.is_set():
            got = self._inbox.get(timeout=0.05)
            if got is not None:
                self.record.append((time.monotonic(), got.topic, got.message))
