"""The camera service as a real process: sim frames, strokes reaching the sim, replay, Kinect via fakenect."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from common.bus import open_bus
from common.errors import ConfigError, HardwareUnavailable
from common.messages import RgbdFrame
from services.camera_kinect.calibration import load_calibration
from services.camera_kinect.kinect_depth import mm_to_raw11, raw11_to_mm
from tests.conftest import REPO, hairbot
from tests.mocks.fakenect import FAKENECT_DIR, fakenect_env
from tools.fakenect_dump import write_fakenect_dump


def half_code_step_mm(mm) -> np.ndarray:
    """Half the depth step between neighbouring 11-bit codes (3.07 mm x depth_m^2) plus rounding."""
    return 0.5 * 3.0711 * (np.asarray(mm, float) / 1000) ** 2 + 1.0


def _collect(inbox, n: int, timeout: float) -> list[RgbdFrame]:
    frames, deadline = [], time.monotonic() + timeout
    while len(frames) < n and time.monotonic() < deadline:
        got = inbox.get(timeout=0.5)
        if got:
            frames.append(got.message)
    return frames


def _camera(router_env, *sets: str, env: dict | None = None) -> subprocess.Popen:
    args = [a for s in sets for a in ("--set", s)]
    return subprocess.Popen(hairbot("run", "camera_kinect", *args), cwd=REPO, env=env or router_env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _stop(proc: subprocess.Popen) -> str:
    proc.send_signal(signal.SIGTERM)
    out, _ = proc.communicate(timeout=10)
    return out


def test_sim_frames_at_the_camera_rate(router_env, bus_settings):
    with open_bus(bus_settings, "t", alive=False) as bus:
        inbox = bus.inbox("camera/rgbd")
        proc = _camera(router_env)
        try:
            frames = _collect(inbox, 45, 90)
        finally:
            out = _stop(proc)
    assert len(frames) == 45, out
    f = frames[-1]
    assert f.source == "sim" and f.rgb.shape == (480, 640, 3) and f.depth.dtype == np.uint16
    assert 500 < np.median(f.depth[f.depth > 0]) < 1500, "the head is about 0.8 m away"
    assert abs(f.K[0, 0] - 525) < 30 and np.allclose(f.T_base_cam[3], [0, 0, 0, 1])
    rate = (len(frames) - 16) / ((frames[-1].stamp_ns - frames[15].stamp_ns) / 1e9)
    # Paced at the configured 30 Hz, never faster; the speed figure itself is `hairbot sim bench`'s.
    assert 8 < rate < 32, f"{rate:.1f} frames/s"


def test_replay_source_publishes_the_recorded_frames(router_env, bus_settings, tmp_path):
    from benchmarks.bus import synthetic_frame
    from common.recording import McapRecorder

    rec = McapRecorder(tmp_path / "cam.mcap", ["camera/rgbd"])
    originals = [synthetic_frame(i) for i in range(3)]
    for f in originals:
        rec.put("camera/rgbd", f.encode())
    rec.close()
    with open_bus(bus_settings, "t", alive=False) as bus:
        inbox = bus.inbox("camera/rgbd")
        proc = _camera(router_env, "camera_kinect.source=replay", f"camera_kinect.replay_file={tmp_path / 'cam.mcap'}")
        try:
            frames = _collect(inbox, 6, 30)
        finally:
            _stop(proc)
    assert len(frames) == 6 and all(f.source == "replay" for f in frames)
    assert any(np.array_equal(frames[-1].rgb, o.rgb) for o in originals)


def test_bad_sources_fail_with_what_to_do(router_env, tmp_path):
    out = subprocess.run(hairbot("run", "camera_kinect", "--set", "camera_kinect.source=replay"), cwd=REPO,
                         env=router_env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 1 and "replay_file '' does not exist" in out.stderr and "hairbot record" in out.stderr
    out = subprocess.run(hairbot("run", "camera_kinect", "--set", "camera_kinect.source=kinect"), cwd=REPO,
                         env=router_env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 1 and "needs a calibration file" in out.stderr
    bad = tmp_path / "cal.json"
    bad.write_text(json.dumps({"K": np.eye(3).tolist(), "T_base_cam": (2 * np.eye(4)).tolist()}))
    with pytest.raises(ConfigError, match="not a rigid transform"):
        load_calibration(bad)


def test_kinect_source_without_the_library_names_the_install_step(monkeypatch):
    from services.camera_kinect import source_kinect

    monkeypatch.setitem(sys.modules, "freenect", None)
    cal = load_calibration(_write_calibration(Path(os.environ.get("TMPDIR", "/tmp")) / "hairbot-cal.json"))
    with pytest.raises(HardwareUnavailable, match="apt-get install libfreenect-dev"):
        source_kinect.KinectSource(cal, 0, 30.0)


def test_raw11_round_trip_within_kinect_quantisation():
    mm = np.arange(500, 4000, 7, dtype=np.uint16)
    back = raw11_to_mm(mm_to_raw11(mm)).astype(float)
    assert np.all(np.abs(back - mm) <= half_code_step_mm(mm))
    assert raw11_to_mm(np.array([2047]))[0] == 0 and mm_to_raw11(np.array([0]))[0] == 2047


def _depth_matches(got: np.ndarray, want_mm: np.ndarray) -> bool:
    want = want_mm.astype(float)
    valid = (want > 0) & (got > 0)
    return valid.mean() > 0.3 and bool(np.all(np.abs(got[valid] - want[valid]) <= half_code_step_mm(want[valid])))


def _write_calibration(path: Path, K=None, T=None) -> Path:
    K = np.array([[525.0, 0, 319.5], [0, 525.0, 239.5], [0, 0, 1]]) if K is None else K
    path.write_text(json.dumps({"K": np.asarray(K).tolist(), "T_base_cam": (np.eye(4) if T is None else T).tolist()}))
    return path


@pytest.mark.skipif(FAKENECT_DIR is None, reason="Debian's libfreenect (fakenect) not installed (.ci/run installs it)")
def test_kinect_source_through_libfreenect_and_fakenect(router_env, bus_settings, tmp_path):
    pytest.importorskip("freenect", reason="the [kinect] extra is not installed (.ci/run installs it)")
    from sim_world.style import HairStyle
    from sim_world.world import World

    world = World(HairStyle.parse("medium-straight", color="blond"), seed=3, motion=0.0)
    sims = [world.render("left", i / 30) for i in range(45)]  # 1.5 s of playback
    write_fakenect_dump([(f.rgb, f.depth_mm) for f in sims], tmp_path / "dump")
    cal = _write_calibration(tmp_path / "camera.json", sims[0].K, sims[0].T_base_cam)
    env = fakenect_env(router_env, tmp_path / "dump", tmp_path)
    with open_bus(bus_settings, "t", alive=False) as bus:
        inbox = bus.inbox("camera/rgbd")
        proc = _camera(router_env, "camera_kinect.source=kinect", "camera_kinect.kinect_depth=raw11",
                       f"camera_kinect.calibration={cal}", env=env)
        try:
            frames = _collect(inbox, 4, 30)
        finally:
            out = _stop(proc)
    assert len(frames) == 4, out
    for f in frames:
        assert f.source == "kinect" and np.allclose(f.K, sims[0].K) and np.allclose(f.T_base_cam, sims[0].T_base_cam)
        assert any(np.array_equal(f.rgb, s.rgb) for s in sims), "colour comes through libfreenect unchanged"
        # Colour and depth are separate streams in libfreenect: the depth may come from a neighbouring frame.
        assert any(_depth_matches(f.depth, s.depth_mm) for s in sims), "depth is the dump's, within code quantisation"


def _stroke_down_the_left_side(n: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """Comb poses (teeth toward the head centre, y along the motion) down the person's left side."""
    from sim_world.head import DEFAULT_CENTRE_M
    from sim_world.sphere_scene import arc_on_sphere

    centre = np.array(DEFAULT_CENTRE_M)
    points = arc_on_sphere((0.2, 0.8, 0.6), (-0.1, 0.95, -0.3), n, centre=centre, radius_m=0.095)
    poses = np.tile(np.eye(4), (n, 1, 1))
    for i, p in enumerate(points):
        z = (centre - p) / np.linalg.norm(centre - p)
        y = points[min(i + 1, n - 1)] - points[max(i - 1, 0)]
        y = y - (y @ z) * z
        y /= np.linalg.norm(y)
        poses[i, :3, :3] = np.column_stack([np.cross(y, z), y, z])
        poses[i, :3, 3] = p
    return poses, time.time() + np.linspace(0, 2, n)


def test_strokes_reach_the_simulated_hair_without_stalling_the_stream(router_env, bus_settings):
    from common.messages import SimStroke

    with open_bus(bus_settings, "t", alive=False) as bus:
        inbox = bus.inbox("camera/rgbd")
        proc = _camera(router_env, "sim.motion=0", "sim.view=left")
        try:
            before = _collect(inbox, 10, 60)[-1]
            poses, times = _stroke_down_the_left_side()
            bus.publisher("sim/stroke").put(SimStroke(trajectory_id="t", poses=poses, times_s=times, width_m=0.06, depth_m=0.02))
            during, changed = [], 0.0
            deadline = time.monotonic() + 60  # combing and re-rendering take a few seconds, in the background
            while changed <= 0.002 and time.monotonic() < deadline:
                during += _collect(inbox, 15, 10)
                changed = (np.abs(during[-1].rgb.astype(int) - before.rgb.astype(int)).max(axis=2) > 40).mean()
        finally:
            out = _stop(proc)
    assert changed > 0.002, "the combed hair looks different"
    gaps = np.diff([f.stamp_ns for f in during]) / 1e9
    # Combing in the frame loop would stall it for the whole combing (1.8 s on a quiet 2-core machine,
    # 15 Dec); in the background a frame may still wait for the combing thread's turn at the GIL
    # (0.51 s once in CI under load).
    assert gaps.max() < 1.0, f"the stream stalled for {gaps.max():.2f} s while combing"
    assert "combing the simulated hair" in out
