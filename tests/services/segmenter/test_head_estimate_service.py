"""head/estimate end to end: the sim camera and the segmenter as processes on a real router,
`hairbot head-reference` saving the reference file, then the segmenter publishing from it."""

from __future__ import annotations

import subprocess
import time

import numpy as np
import pytest

from common.bus import open_bus
from common.jaco.safety_settings import DEFAULT_HEAD_CENTRE_M
from common.messages import HeadEstimate
from tests.conftest import REPO, hairbot


def start(env: dict, *args: str) -> subprocess.Popen:
    return subprocess.Popen(hairbot("run", *args, "--set", "priority.camera_kinect=0", "--set", "priority.segmenter=0"),
                            cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def stop(proc: subprocess.Popen) -> str:
    proc.terminate()
    try:
        return proc.communicate(timeout=10)[1]
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.communicate()[1]


@pytest.mark.timeout(240)
def test_a_reference_then_estimates_of_the_head_where_it_sits(router_env, bus_settings, tmp_path):
    camera = start(router_env, "camera_kinect")
    segmenter = start(router_env, "segmenter")
    reference = tmp_path / "head.npz"
    try:
        taken = subprocess.run(hairbot("head-reference", str(reference), "--timeout", "90"), cwd=REPO, env=router_env,
                               capture_output=True, text=True, timeout=120)
        assert taken.returncode == 0, taken.stderr
        assert "head_reference" in taken.stdout and reference.is_file()
        stop(segmenter)
        segmenter = start(router_env, "segmenter", "--set", f"segmenter.head_reference={reference}")
        estimates: list[HeadEstimate] = []
        with open_bus(bus_settings, "test-head", alive=False) as bus:
            inbox = bus.inbox("head/estimate")
            deadline = time.monotonic() + 90
            while len(estimates) < 10 and time.monotonic() < deadline:
                got = inbox.get(timeout=1.0)
                if got is not None:
                    estimates.append(got.message)
        assert len(estimates) >= 10, stop(segmenter)[-3000:]
        assert all(e.ok for e in estimates), [e.reason for e in estimates if not e.ok]
        # The simulated person sits at the default position and sways a few mm about it.
        errors = [np.linalg.norm(e.centre_m - DEFAULT_HEAD_CENTRE_M) for e in estimates]
        assert max(errors) < 0.015, errors
        assert all(e.matched > 100 for e in estimates)
    finally:
        stop(segmenter)
        stop(camera)


def test_a_bad_reference_file_stops_the_segmenter_with_what_to_do(router_env, tmp_path):
    bad = tmp_path / "not_a_reference.npz"
    np.savez(bad, something=np.zeros(3))
    done = subprocess.run(hairbot("run", "segmenter", "--set", f"segmenter.head_reference={bad}"), cwd=REPO,
                          env=router_env, capture_output=True, text=True, timeout=120)
    assert done.returncode != 0 and "hairbot head-reference" in done.stderr, done.stderr[-2000:]
