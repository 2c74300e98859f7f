"""Record then replay through real processes: every message comes back, in order, byte-identical."""

from __future__ import annotations

import signal
import subprocess
import threading
import time

from mcap.reader import make_reader

from benchmarks.bus import synthetic_frame
from common.bus import open_bus
from common.messages import PathRequest
from common.recording import McapRecorder, read_recording
from tests.conftest import REPO, hairbot


def per_topic(items):
    out = {}
    for topic, data in items:
        out.setdefault(topic, []).append(data)
    return out


class LosslessPublisher:
    """Puts encoded messages reliably. These tests are about the recorder; a live stream's
    publisher may drop frames on a busy machine by design, which failed a CI run once."""

    def __init__(self, bus, name):
        self._pub, self._compress = bus.raw_publisher(name, lossless=True), bus.settings.compress_images

    def put(self, message) -> bytes:
        data = message.encode(compress=self._compress)
        self._pub.put(data)
        return data

    def has_subscribers(self) -> bool:
        return bool(self._pub.matching_status.matching)


def _start_recorder(router_env, bus, out, topics):
    proc = subprocess.Popen(hairbot("record", str(out), "--keys", *topics), cwd=REPO, env=router_env,
                            stderr=subprocess.PIPE, text=True)
    pubs = {t: LosslessPublisher(bus, t) for t in topics}
    deadline = time.monotonic() + 30
    while not all(p.has_subscribers() for p in pubs.values()):
        assert time.monotonic() < deadline and proc.poll() is None, "recorder did not subscribe"
        time.sleep(0.05)
    time.sleep(0.2)
    return proc, pubs


def test_record_then_replay_is_byte_identical_and_in_order(router_env, bus_settings, tmp_path):
    out = tmp_path / "run.mcap"
    sent: list[tuple[str, bytes]] = []
    with open_bus(bus_settings, "test", alive=False) as bus:
        proc, pubs = _start_recorder(router_env, bus, out, ["path/request", "camera/rgbd"])
        for i in range(30):
            sent.append(("path/request", pubs["path/request"].put(PathRequest(request_id=f"r{i}", x=1.0, y=2.0))))
            if i % 3 == 0:
                sent.append(("camera/rgbd", pubs["camera/rgbd"].put(synthetic_frame(i))))
            time.sleep(0.02)
        # The recorder cannot be asked what it has: give a loaded machine time to deliver (1 s
        # was too short twice in a full CI run at load ~5 on 2 cores).
        time.sleep(3.0)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(10) == 0, proc.stderr.read()
        recorder_said = proc.stderr.read()

    recorded = [(r.topic, r.data) for r in read_recording(out)]
    counts = {t: len(v) for t, v in per_topic(recorded).items()}, {t: len(v) for t, v in per_topic(sent).items()}
    # Commands overtake frames (priority): order holds per topic.
    assert per_topic(recorded) == per_topic(sent), f"recorded / sent per topic {counts}; the recorder said: {recorder_said}"
    log_times = [r.log_time_ns for r in read_recording(out)]
    span_s = (log_times[-1] - log_times[0]) / 1e9

    got: list[tuple[str, bytes]] = []
    lock = threading.Lock()
    with open_bus(bus_settings, "test-replay", alive=False) as bus:
        for topic in ("path/request", "camera/rgbd"):
            bus.subscribe_raw(bus.key(topic), lambda s, t=topic: (lock.acquire(), got.append((t, s.payload.to_bytes())), lock.release()))
        time.sleep(0.5)
        t0 = time.monotonic()
        rc = subprocess.run(hairbot("replay", str(out)), cwd=REPO, env=router_env, capture_output=True, text=True, timeout=60)
        elapsed = time.monotonic() - t0
        deadline = time.monotonic() + 10
        while len(got) < len(sent) and time.monotonic() < deadline:
            time.sleep(0.05)
    assert rc.returncode == 0, rc.stderr
    assert per_topic(got) == per_topic(sent)
    assert elapsed >= 0.9 * span_s, "replay keeps the original timing"


def test_kill_9_loses_at_most_the_last_chunk(router_env, bus_settings, tmp_path):
    out = tmp_path / "killed.mcap"
    with open_bus(bus_settings, "test", alive=False) as bus:
        proc, pubs = _start_recorder(router_env, bus, out, ["camera/rgbd"])
        frames = [pubs["camera/rgbd"].put(synthetic_frame(i)) or time.sleep(0.05) for i in range(20)]
        time.sleep(1.0)
        proc.send_signal(signal.SIGKILL)
        proc.wait(5)
    got = list(read_recording(out))
    per_chunk = 4 * 1024 * 1024 // len(synthetic_frame(0).encode()) + 1
    assert len(frames) - per_chunk <= len(got) < len(frames) + 1
    assert all(r.topic == "camera/rgbd" for r in got)
    # Issue 25: the stock reader raised RecordLengthLimitExceeded on such a file; it reads the same now.
    with out.open("rb") as f:
        stock = [(channel.topic, message.data) for _, channel, message in make_reader(f).iter_messages()]
    assert len(got) > 0 and stock == [(r.topic, r.data) for r in got]


def test_a_closed_recording_holds_every_message_and_its_footer(tmp_path, capsys):
    # Short messages stay in the chunk until it is written at close: a writer that drops its last
    # buffered bytes loses them all (it did, with an unbuffered file under mcap's own buffer).
    out = tmp_path / "short.mcap"
    recorder = McapRecorder(out, ["path/request"])
    sent = [PathRequest(request_id=f"r{i}", x=1.0 + i, y=2.0).encode() for i in range(40)]
    for data in sent:
        recorder.put("path/request", data)
    recorder.close()
    assert [r.data for r in read_recording(out)] == sent
    assert "ends early" not in capsys.readouterr().err
    with out.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count == len(sent)  # the full summary, not a provisional end
        assert [m.data for _, _, m in reader.iter_messages()] == sent
