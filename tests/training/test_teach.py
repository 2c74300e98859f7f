"""`hairbot teach` on a few small "taught" frames: it learns them, writes only its own file, and a
kill leaves nothing behind."""

from __future__ import annotations

import hashlib
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from services.segmenter.model import DEFAULT_WEIGHTS_PATH
from tests.training.conftest import blob_image
from training.datasets import TEST, TRAIN
from training.teach import teach_folder

ROOT = Path(__file__).resolve().parents[2]


def _taught(root: Path, count: int = 5) -> Path:
    rng = np.random.default_rng(3)
    for i in range(count):
        rgb, mask = blob_image(rng, (128, 96))
        folder = root / f"frame{i}"
        folder.mkdir(parents=True)
        cv2.imwrite(str(folder / "rgb.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        cv2.imwrite(str(folder / "mask.png"), mask.astype(np.uint8) * 255)
    return root


def _teach(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "tools.cli", "teach", *args], cwd=ROOT, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, **kw)


def test_the_folder_holds_one_frame_out(tmp_path):
    data = teach_folder(_taught(tmp_path / "t"))
    assert [data.meta(i)["split"] for i in range(len(data))] == [TRAIN] * 4 + [TEST]
    assert teach_folder(tmp_path / "t", "frame1").split(TEST).meta(0)["frame"] == "frame1"
    with pytest.raises(ValueError, match="at least 2"):
        teach_folder(tmp_path / "nothing")
    with pytest.raises(ValueError, match="no taught frame named"):
        teach_folder(tmp_path / "t", "frame9")


@pytest.mark.timeout(300)
def test_teaching_learns_the_frames_and_writes_only_its_own_file(tmp_path):
    base_hash = hashlib.sha256(DEFAULT_WEIGHTS_PATH.read_bytes()).hexdigest()
    out = tmp_path / "person.pt"
    proc = _teach(str(_taught(tmp_path / "t")), "--out", str(out), "--epochs", "4", "--lr", "0.001", "--batch-size", "4")
    stdout, stderr = proc.communicate(timeout=280)
    assert proc.returncode == 0, stderr
    found = re.search(r"held-out frame frame4: IoU ([0-9.]+) with .*, ([0-9.]+) with", stdout)
    assert found, stdout
    before, after = float(found.group(1)), float(found.group(2))
    assert after > before, (before, after)
    from services.segmenter.segment import Segmenter

    Segmenter.from_weights(out)  # a weights file the segmenter loads
    assert hashlib.sha256(DEFAULT_WEIGHTS_PATH.read_bytes()).hexdigest() == base_hash, "the shipped weights untouched"
    same = _teach(str(tmp_path / "t"), "--out", str(DEFAULT_WEIGHTS_PATH))
    assert same.wait(timeout=120) == 2 and "must not be the weights it starts from" in same.stderr.read()


@pytest.mark.timeout(120)
def test_a_killed_teaching_leaves_no_weights(tmp_path):
    out = tmp_path / "person.pt"
    proc = _teach(str(_taught(tmp_path / "t")), "--out", str(out), "--epochs", "200", "--batch-size", "4")
    time.sleep(8)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert not out.exists() and not list(tmp_path.glob("person.pt*"))
