"""The Teach mode through the segmenter as a process on a real router, the sim camera beside it:
capture frames the segmenter masked, correct them, train in the background (a child process),
keep the new weights, restore the old; cancel, and a killed training process, leave the weights in
use as they were."""

from __future__ import annotations

import hashlib
import os
import signal
import time

import numpy as np
import psutil
import pytest

from common.bus import open_bus
from common.messages import TeachRequest, UserSettings

from .test_head_estimate_service import start, stop


class Teacher:
    """The page's side, played over the bus: ui/settings with the profile, teach requests, and what
    comes back."""

    def __init__(self, bus, profile: str):
        self.bus, self.profile = bus, profile
        self.inbox = bus.inbox("hair/mask", "teach/state", "teach/frame")
        self.settings = bus.publisher("ui/settings")
        self.requests = bus.publisher("teach/request")
        self.state, self.frames, self.mask = None, [], None
        self._n = 0

    def pump(self, seconds: float = 0.2) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.settings.put(UserSettings(profile=self.profile))
            got = self.inbox.get(timeout=0.05)
            if got is None:
                continue
            if got.topic == "teach/state":
                self.state = got.message
            elif got.topic == "teach/frame":
                self.frames.append(got.message)
            elif got.topic == "hair/mask":
                self.mask = got.message

    def until(self, what, timeout: float = 60.0, why: str = ""):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.pump()
            value = what()
            if value:
                return value
        raise AssertionError(f"timed out waiting for {why}; state: {self.state}")

    def send(self, op: str, **fields) -> str:
        self._n += 1
        rid = f"r{self._n}"
        self.requests.put(TeachRequest(request_id=rid, op=op, profile=self.profile, **fields))
        return rid

    def reply(self, rid: str, timeout: float = 30.0):
        return self.until(lambda: next((f for f in self.frames if f.request_id == rid), None), timeout, f"the answer to {rid}")


def _digest(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.timeout(400)
def test_capture_correct_train_keep_restore_cancel_and_kill(router_env, bus_settings, tmp_path):
    profiles = tmp_path / "profiles"
    still = ("--set", "sim.view=front", "--set", "sim.motion=0")
    camera = start(router_env, "camera_kinect", *still)
    segmenter = start(router_env, "segmenter", "--set", f"segmenter.profiles_dir={profiles}", "--set", "segmenter.teach_minutes=0.05")
    try:
        with open_bus(bus_settings, "test-teach", alive=False) as bus:
            t = Teacher(bus, "ada")
            t.until(lambda: t.state is not None and t.mask is not None, 120, "the segmenter's first state and mask")
            assert t.state.weights == "shipped" and t.state.frames == [] and t.state.status == "idle"

            t.send("train")
            t.until(lambda: "at least 2" in t.state.message, why="a refusal to train on nothing")

            taught = []
            for _ in range(3):
                t.pump(0.3)
                rid = t.send("capture", frame_seq=t.mask.frame_seq)
                captured = t.reply(rid)
                assert captured.kind == "captured" and captured.mask.shape == captured.rgb.shape[:2]
                taught.append(captured)
            assert len(t.until(lambda: t.state.frames if len(t.state.frames) == 3 else None)) == 3

            rid = t.send("suggest", frame_id=taught[0].frame_id, mask=taught[0].mask)
            suggestion = t.reply(rid)
            assert suggestion.kind == "suggestion" and suggestion.mask.any()

            for frame in taught[:2]:
                t.send("correct", frame_id=frame.frame_id, mask=frame.mask)
            t.until(lambda: len(t.state.corrected) == 2, why="two corrected frames")
            t.send("correct", frame_id=taught[2].frame_id, mask=np.zeros((4, 4), np.uint8))
            t.until(lambda: "Could not correct" in t.state.message, why="a refusal of a mask of the wrong size")

            # Train, then keep: the profile's own weights, the picture before and after.
            t.send("train")
            t.until(lambda: t.state.status == "training", why="training to start")
            t.until(lambda: t.state.status in ("trained", "failed"), 240, "training to end")
            assert t.state.status == "trained", t.state.message
            assert -1.0 < t.state.iou_before <= 1.0 and -1.0 < t.state.iou_after <= 1.0
            picture = t.until(lambda: next((f for f in t.frames if f.kind == "before_after"), None), why="the before/after picture")
            assert picture.after.shape == picture.mask.shape
            candidate = profiles / "ada" / "candidate.pt"
            trained = _digest(candidate)
            t.send("keep")
            t.until(lambda: t.state.weights == "taught", why="the taught weights in use")
            assert _digest(profiles / "ada" / "weights.pt") == trained and not candidate.exists()
            assert t.state.can_restore
            t.profile = "bea"  # another person, then back: the segmenter loads each one's weights, no restart
            t.until(lambda: t.state.profile == "bea" and t.state.weights == "shipped", why="bea on the shipped weights")
            t.profile = "ada"
            t.until(lambda: t.state.profile == "ada" and t.state.weights == "taught", why="ada's taught weights again")

            t.send("restore")
            t.until(lambda: t.state.weights == "shipped", why="the shipped weights back")
            assert _digest(profiles / "ada" / "previous.pt") == trained
            t.send("restore")
            t.until(lambda: t.state.weights == "taught", why="a second restore undoing the first")
            in_use = _digest(profiles / "ada" / "weights.pt")

            # Cancel: the weights in use unchanged, no candidate.
            t.send("train")
            t.until(lambda: t.state.status == "training", why="training to start again")
            t.send("forget", frame_id=taught[0].frame_id)
            t.until(lambda: "training is reading these frames" in t.state.message, why="a refusal to forget a frame in training")
            t.send("cancel")
            t.until(lambda: t.state.status == "idle" and "Cancelled" in t.state.message, why="the cancel")
            assert _digest(profiles / "ada" / "weights.pt") == in_use and not candidate.exists()

            # A kill of the training process: said, and the weights in use unchanged.
            t.send("train")
            t.until(lambda: t.state.status == "training", why="training to start a third time")
            children = psutil.Process(segmenter.pid).children(recursive=True)
            teachers = [c for c in children if "teach" in " ".join(c.cmdline())]
            assert teachers, [c.cmdline() for c in children]
            os.kill(teachers[0].pid, signal.SIGKILL)
            t.until(lambda: t.state.status == "failed", why="the killed training to be reported")
            assert "unchanged" in t.state.message
            assert _digest(profiles / "ada" / "weights.pt") == in_use and not candidate.exists()
            t.until(lambda: t.mask is not None and time.time_ns() - t.mask.stamp_ns < 1e9, why="masks still coming")
    finally:
        log = stop(segmenter)
        stop(camera)
    assert "Traceback" not in log, log[-3000:]
