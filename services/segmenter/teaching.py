"""The segmenter's side of the Teach mode (issue 24): captured frames and their corrections kept in
the person's profile, the one-click suggestion, training in a child process (`hairbot teach`, so
a crash or a kill of it never touches the weights in use), and keep / restore.

`TeachDesk` is driven by the service's loop: `handle` answers a TeachRequest, `poll` follows the
training, `state` says where things stand. Keep and restore return the profile whose weights the
loop should load in place of its own; the desk loads weights only for the before/after picture.
"""

from __future__ import annotations

import collections
import json
import logging
import os
import signal
import subprocess
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from common.messages import RgbdFrame, TeachFrame, TeachRequest, TeachState
from services.segmenter.mask_suggestion import suggest_mask
from services.segmenter.profiles import Profile

LIVE_RATE_HZ = 20.0  # the hair mask rate combing needs
CANCEL_GRACE_S = 5.0


@dataclass(frozen=True)
class TeachSettings:
    minutes: float = 10.0  # training stops before an epoch that would end past this
    epochs: int = 200
    threads: int = 0  # torch threads of the training process; 0: all cores


class Training:
    """One `hairbot teach` child process: its progress lines read in a thread, its log in a file."""

    def __init__(self, argv: list[str], log_path: Path, env: dict[str, str]):
        self.progress, self.result = 0.0, None
        self._log = log_path.open("w")
        self.proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=self._log, text=True, env=env,
                                     start_new_session=True)  # its own group: a cancel kills its workers too
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            try:
                report = json.loads(line)
            except ValueError:
                continue
            if report.get("done"):
                self.result = report
            elif "epoch" in report:
                self.progress = max(report["epoch"] / report["epochs"], report["seconds"] / (60.0 * report["minutes"]))

    def finished(self) -> int | None:
        """The exit code once the process has ended and its output is read; None while it runs."""
        code = self.proc.poll()
        if code is None:
            return None
        self._reader.join(2.0)
        self._log.close()
        return code

    def cancel(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(CANCEL_GRACE_S)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        self.finished()


class TeachDesk:
    def __init__(self, profiles_dir: Path, shipped: Path, settings: TeachSettings, log: logging.Logger,
                 frame_of: Callable[[int], tuple[RgbdFrame, np.ndarray, np.ndarray] | None], load: Callable[[Path], Any]):
        """frame_of(seq): a recent camera frame, the segmenter's mask and probability of it, or None;
        load(weights): a Segmenter of those weights (for the before/after picture)."""
        self.root, self.shipped, self.settings, self.log, self._frame_of = profiles_dir, shipped, settings, log, frame_of
        self._load = load
        self.training: Training | None = None
        self.training_profile = self.held_out = ""  # who is being taught, and the frame kept out to check it
        self.status, self.message = "idle", ""
        self.iou_before = self.iou_after = -1.0

    def profile(self, name: str) -> Profile:
        return Profile(self.root, name, self.shipped)

    # --- requests ---------------------------------------------------------------------------

    def handle(self, req: TeachRequest) -> tuple[list[TeachFrame], str | None]:
        """Answer one request: (frames for the page, the profile whose weights to load now or None).
        Errors are said in the state's message, never raised: a bad request changes nothing."""
        p = self.profile(req.profile)
        try:
            if req.op in ("correct", "forget") and self.training is not None and self.training_profile == p.name:
                raise ValueError("training is reading these frames: wait for it to end, or cancel it")
            if req.op == "capture":
                return [self._capture(p, req)], None
            if req.op == "open":
                rgb, _, _, mask = p.frame(req.frame_id)
                return [TeachFrame(request_id=req.request_id, frame_id=req.frame_id, kind="captured", rgb=rgb,
                                   mask=mask.astype(np.uint8))], None
            if req.op == "correct":
                p.correct(req.frame_id, req.mask.astype(bool))
                self._say(f"Saved the correction of {req.frame_id}. {self._count(p)}")
            elif req.op == "suggest":
                rgb, depth, _, _ = p.frame(req.frame_id)
                if req.mask.shape != rgb.shape[:2]:
                    raise ValueError("the mask does not have the frame's size")
                network, probability = p.network(req.frame_id)
                hair = suggest_mask(rgb, depth, req.mask.astype(bool), probability, network)
                self._say("Suggested: the mask snapped to the image's edges and the depth. Check it, then save.")
                return [TeachFrame(request_id=req.request_id, frame_id=req.frame_id, kind="suggestion", rgb=rgb,
                                   mask=hair.astype(np.uint8))], None
            elif req.op == "forget":
                p.forget(req.frame_id)
                self._say(f"Forgot {req.frame_id}. {self._count(p)}")
            elif req.op == "train":
                self._start(p)
            elif req.op == "cancel":
                self._cancel()
            elif req.op == "keep":
                if self.training is not None:
                    raise ValueError("training is still running")
                p.keep()
                self.status, self.iou_before, self.iou_after = "idle", -1.0, -1.0
                self._say(f"Now using the weights taught for {p.name}. Restore goes back to the ones before.")
                return [], p.name
            elif req.op == "restore":
                p.restore()
                self._say(f"Restored the weights {p.name} had before ({'taught' if p.uses_taught() else 'shipped'}).")
                return [], p.name
        except (OSError, ValueError) as error:
            self._say(f"Could not {req.op}: {error}")
        return [], None

    def _capture(self, p: Profile, req: TeachRequest) -> TeachFrame:
        got = self._frame_of(req.frame_seq)
        if got is None:
            raise ValueError("that frame is gone (the segmenter keeps the last second): capture again")
        frame, mask, probability = got
        frame_id = p.add_frame(frame.seq, frame.rgb, frame.depth_mm(), frame.K, mask, probability)
        self._say(f"Captured {frame_id}: paint what the mask got wrong, then save. {self._count(p)}")
        return TeachFrame(request_id=req.request_id, frame_id=frame_id, kind="captured", rgb=frame.rgb, mask=mask.astype(np.uint8))

    def _count(self, p: Profile) -> str:
        n = len(p.corrected())
        return f"{n} frame{'s' if n != 1 else ''} corrected" + ("." if n >= 2 else " (train needs 2: one is kept out to check).")

    # --- training -----------------------------------------------------------------------------

    def _start(self, p: Profile) -> None:
        if self.training is not None:
            raise ValueError("training is already running")
        if len(p.corrected()) < 2:
            raise ValueError("correct at least 2 frames first (one is kept out of training to check the result)")
        p.candidate.unlink(missing_ok=True)
        self.held_out = p.corrected()[-1]  # the newest correction checks the training, and the picture shows it
        argv = [sys.executable, "-m", "tools.cli", "teach", str(p.frames_dir), "--out", str(p.candidate),
                "--hold-out", self.held_out, "--weights", str(self.shipped), "--minutes", f"{self.settings.minutes:g}",
                "--epochs", str(self.settings.epochs), "--progress"]
        env = dict(os.environ)
        if self.settings.threads:
            env["OMP_NUM_THREADS"] = str(self.settings.threads)
        self.training, self.training_profile = Training(argv, p.folder / "training.log", env), p.name
        self.status, self.iou_before, self.iou_after = "training", -1.0, -1.0
        self._say(f"Learning {p.name}'s hair from {len(p.corrected())} frames, for at most {self.settings.minutes:g} min.")

    def _cancel(self) -> None:
        if self.training is None:
            raise ValueError("nothing is training")
        self.training.cancel()
        self.training, self.status = None, "idle"
        self._say("Cancelled: the weights in use are unchanged.")

    def poll(self) -> tuple[bool, TeachFrame | None]:
        """Follow the training: (whether it just ended, the before/after picture when it succeeded)."""
        t = self.training
        if t is None or (code := t.finished()) is None:
            return False, None
        self.training = None
        p = self.profile(self.training_profile)
        picture = self._before_after(p) if code == 0 and t.result is not None and p.candidate.is_file() else None
        if picture is None:
            self.status = "failed"
            self._say(f"Training failed (exit {code}): {_last_line(p.folder / 'training.log')}. The weights in use are unchanged.")
            return True, None
        self.status = "trained"
        self._say(f"Trained. On the frame kept out: IoU {self.iou_before:.2f} with the weights in use, "
                  f"{self.iou_after:.2f} with the new ones. Keep them, or carry on with the ones in use.")
        return True, picture

    def _before_after(self, p: Profile) -> TeachFrame | None:
        """The frame kept out of training, its hair with the weights in use and with the new ones
        (each frame alone, as the segmenter publishes it), scored against its correction."""
        frame_id = self.held_out
        try:
            rgb, depth, K, corrected = p.frame(frame_id)
            after = self._load(p.candidate).segment_image(rgb, depth, K, faces=False).mask
            before = self._load(p.weights()).segment_image(rgb, depth, K, faces=False).mask
        except (OSError, ValueError, RuntimeError, KeyError) as error:
            self.log.error("teach: the new weights of %s cannot be used: %s", p.name, error)
            p.candidate.unlink(missing_ok=True)
            return None
        self.iou_before, self.iou_after = _iou(before, corrected), _iou(after, corrected)
        return TeachFrame(frame_id=frame_id, kind="before_after", rgb=rgb, mask=before.astype(np.uint8), after=after.astype(np.uint8))

    def state(self, name: str, mask_rate_hz: float, in_use: Path) -> TeachState:
        """in_use: the weights the segmenter has loaded."""
        p = self.profile(name)
        training = self.training is not None
        status = self.status if self.training_profile == name or training else "idle"
        progress = 1.0 if status == "trained" else self.training.progress if training else 0.0
        return TeachState(profile=name, weights="taught" if in_use == p.taught_weights else "shipped", frames=p.frames()[-64:],
                          corrected=p.corrected()[-64:], status=status, progress=min(1.0, progress),
                          iou_before=max(-1.0, self.iou_before), iou_after=max(-1.0, self.iou_after),
                          can_restore=p.can_restore(), comb_ok=self.comb_ok(mask_rate_hz), message=self.message[:400])

    def comb_ok(self, mask_rate_hz: float) -> bool:
        """Combing needs the live mask rate: while training runs it is allowed only if the machine keeps it."""
        return self.training is None or mask_rate_hz >= LIVE_RATE_HZ

    def close(self) -> None:
        if self.training is not None:
            self.training.cancel()
            self.training = None

    def _say(self, text: str) -> None:
        self.message = text
        self.log.info("teach: %s", text)


class RecentFrames:
    """The last second of segmented frames with their masks and probabilities (uint8, as in
    hair/mask), so the page can capture the one it showed: the frame asked for, or the newest segmented before it (a busy
    segmenter skips frames; the page shows each frame with the newest mask)."""

    def __init__(self, keep: int = 30):
        self._frames: collections.OrderedDict[int, tuple[RgbdFrame, np.ndarray, np.ndarray]] = collections.OrderedDict()
        self._keep = keep

    def add(self, frame: RgbdFrame, mask: np.ndarray, probability: np.ndarray) -> None:
        self._frames[frame.seq] = (frame, mask, probability)
        while len(self._frames) > self._keep:
            self._frames.popitem(last=False)

    def get(self, seq: int) -> tuple[RgbdFrame, np.ndarray, np.ndarray] | None:
        before = [s for s in self._frames if s <= seq]
        return self._frames[max(before)] if before else None


class MaskRate:
    """Hair masks published per second over the last `window_s`."""

    def __init__(self, window_s: float = 2.0):
        self._times: collections.deque[float] = collections.deque()
        self._window = window_s

    def tick(self, now: float) -> None:
        self._times.append(now)

    def hz(self, now: float) -> float:
        while self._times and self._times[0] < now - self._window:
            self._times.popleft()
        return len(self._times) / self._window


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    union = np.count_nonzero(a | b)
    return float(np.count_nonzero(a & b) / union) if union else 1.0


def _last_line(path: Path) -> str:
    try:
        lines = [line for line in path.read_text().splitlines() if line.strip()]
    except OSError:
        return "no log"
    return lines[-1][-200:] if lines else "no output"
