"""`hairbot up --rerun save FILE`: the services' published messages land in one rerun recording."""

from __future__ import annotations

import signal
import subprocess
import time

import pytest

from tests.conftest import REPO, free_port, hairbot
from tools.launcher import close_rrd


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_rerun_save_records_camera_entities_in_a_closed_file(up_env, tmp_path, stop):
    """Issue 25: stopped with Ctrl-C, the file failed `rerun rrd verify` ("Missing RRD footer") and
    held one chunk per log call; now it is closed and compacted however `hairbot up` stops."""
    rrd = tmp_path / "run.rrd"
    stream = tmp_path / "run.rrd.stream"
    up = subprocess.Popen(hairbot("up", "--services", "camera_kinect", "--rerun", "save", str(rrd),
                                  "--rerun-port", str(free_port())),
                          cwd=REPO, env=up_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (not stream.exists() or stream.stat().st_size < 2_000_000):
        assert up.poll() is None, up.stdout.read()
        time.sleep(0.5)
    up.send_signal(stop)
    out, _ = up.communicate(timeout=60)
    assert up.returncode == 0, out
    assert f"rerun: saved {rrd}" in out and not stream.exists(), out
    verify = subprocess.run(["rerun", "rrd", "verify", str(rrd)], capture_output=True, text=True, timeout=60)
    assert verify.returncode == 0, verify.stdout + verify.stderr
    stats = subprocess.run(["rerun", "rrd", "stats", str(rrd)], capture_output=True, text=True, timeout=60)
    for entity in ("/camera/rgbd", "/camera/rgbd/rgb", "/camera/rgbd/depth"):
        assert f"{entity}:" in stats.stdout, stats.stdout + stats.stderr


def test_a_rerun_stream_that_cannot_be_closed_is_kept_and_named(tmp_path):
    rrd = tmp_path / "run.rrd"
    (tmp_path / "run.rrd.stream").write_bytes(b"not an rrd stream")
    said = close_rrd(rrd)
    assert "could not close" in said and "rerun rrd optimize" in said and (tmp_path / "run.rrd.stream").exists()
    assert close_rrd(tmp_path / "other.rrd").startswith("rerun: no recording")


def test_every_sample_message_is_logged_to_a_recording_file(tmp_path):
    """The visualizer turns each topic's sample message (the head estimate's sphere too) into
    rerun archetypes; the saved file holds the head's entity."""
    import rerun as rr

    from common.observe import Visualizer
    from tests.common.samples import samples

    rrd = tmp_path / "samples.rrd"
    rr.init("hairbot-test", spawn=False)
    rr.save(str(rrd))
    visualizer = Visualizer(max_image_hz=1000.0)
    for topic, message in samples().items():
        visualizer.log(topic, message)
    rr.disconnect()
    stats = subprocess.run(["rerun", "rrd", "stats", str(rrd)], capture_output=True, text=True, timeout=60)
    for entity in ("/head/estimate", "/arm/state/force_n", "/hair/mask"):
        assert f"{entity}:" in stats.stdout, stats.stdout + stats.stderr
