"""Per-person segmenter weights and the frames taught for them, in one folder per profile.

    PROFILES/NAME/weights.pt       the taught weights in use (absent: the shipped ones)
    PROFILES/NAME/previous.pt      the weights used before the last keep or restore
    PROFILES/NAME/previous.shipped (a marker) the weights used before were the shipped ones
    PROFILES/NAME/candidate.pt     trained, not yet kept (written by `hairbot teach`, aside then renamed)
    PROFILES/NAME/frames/ID/       rgb.png, depth.png, camera.json, network.png and probability.png
                                   (the segmenter's mask and probability when captured), mask.png (the
                                   caregiver's correction)

Keep and restore only rename files, each rename atomic: a crash between two of them leaves at
worst the shipped weights in use and the taught ones still on disk, never a half-written file.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path

import cv2
import numpy as np

from common.messages import check_profile_name


def default_profiles_dir(env: dict[str, str] | None = None) -> Path:
    """$XDG_DATA_HOME/hairbot/profiles, else ~/.local/share/hairbot/profiles."""
    env = dict(os.environ) if env is None else env
    base = Path(env["XDG_DATA_HOME"]) if env.get("XDG_DATA_HOME") else Path.home() / ".local" / "share"
    return base / "hairbot" / "profiles"


class Profile:
    """One person's folder. Nothing is written until something is taught."""

    def __init__(self, root: Path, name: str, shipped: Path):
        check_profile_name(name)
        self.name, self.folder, self.shipped = name, root / name, shipped

    @property
    def taught_weights(self) -> Path:
        return self.folder / "weights.pt"

    @property
    def candidate(self) -> Path:
        return self.folder / "candidate.pt"

    @property
    def frames_dir(self) -> Path:
        return self.folder / "frames"

    def weights(self) -> Path:
        """The weights the segmenter uses for this person."""
        return self.taught_weights if self.taught_weights.is_file() else self.shipped

    def uses_taught(self) -> bool:
        return self.taught_weights.is_file()

    def can_restore(self) -> bool:
        return (self.folder / "previous.pt").is_file() or (self.folder / "previous.shipped").is_file()

    def keep(self) -> None:
        """The candidate becomes the weights in use; those in use until now become the previous ones."""
        if not self.candidate.is_file():
            raise FileNotFoundError("there are no new weights to keep: train first")
        self._set_previous_to_current()
        os.replace(self.candidate, self.taught_weights)

    def restore(self) -> None:
        """Back to the previous weights; the ones in use until now become the previous (restore again
        to undo)."""
        previous, shipped_marker = self.folder / "previous.pt", self.folder / "previous.shipped"
        if not self.can_restore():
            raise FileNotFoundError("no earlier weights are kept for this person")
        held = self.folder / "restoring.pt"
        if previous.is_file():
            os.replace(previous, held)
        else:
            shipped_marker.unlink()
        self._set_previous_to_current()  # moves the taught weights in use, if any, to previous.pt
        if held.is_file():
            os.replace(held, self.taught_weights)

    def _set_previous_to_current(self) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        marker = self.folder / "previous.shipped"
        if self.uses_taught():
            os.replace(self.taught_weights, self.folder / "previous.pt")
            marker.unlink(missing_ok=True)
        else:
            (self.folder / "previous.pt").unlink(missing_ok=True)
            marker.touch()

    # --- taught frames ----------------------------------------------------------------------

    def frames(self) -> list[str]:
        """Captured frames, oldest first."""
        if not self.frames_dir.is_dir():
            return []
        return sorted(d.name for d in self.frames_dir.iterdir() if (d / "rgb.png").is_file())

    def corrected(self) -> list[str]:
        return [f for f in self.frames() if (self.frames_dir / f / "mask.png").is_file()]

    def add_frame(self, seq: int, rgb: np.ndarray, depth_mm: np.ndarray, K: np.ndarray, network_mask: np.ndarray,
                  probability: np.ndarray) -> str:
        """Store a captured frame (probability uint8 0..255, as in hair/mask); returns its id (sortable by
        capture time)."""
        frame_id = f"{time.strftime('%Y%m%d-%H%M%S')}-{seq}"
        out = self.frames_dir / frame_id
        partial = out.with_name(frame_id + ".partial")
        shutil.rmtree(partial, ignore_errors=True)
        partial.mkdir(parents=True)
        _write(partial / "rgb.png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        _write(partial / "depth.png", depth_mm.astype(np.uint16))
        _write(partial / "network.png", network_mask.astype(np.uint8) * 255)
        _write(partial / "probability.png", probability.astype(np.uint8))
        (partial / "camera.json").write_text(json.dumps({"K": np.asarray(K).tolist(), "depth_scale": 0.001}))
        os.replace(partial, out)
        return frame_id

    def frame(self, frame_id: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(rgb, depth mm, K, the mask to edit: the correction if any, else the network's) of a frame."""
        folder = self._frame_folder(frame_id)
        rgb = cv2.cvtColor(cv2.imread(str(folder / "rgb.png")), cv2.COLOR_BGR2RGB)
        depth = cv2.imread(str(folder / "depth.png"), cv2.IMREAD_UNCHANGED)
        K = np.array(json.loads((folder / "camera.json").read_text())["K"])
        mask_file = folder / "mask.png" if (folder / "mask.png").is_file() else folder / "network.png"
        return rgb, depth, K, cv2.imread(str(mask_file), cv2.IMREAD_GRAYSCALE) > 127

    def network(self, frame_id: str) -> tuple[np.ndarray, np.ndarray]:
        """The segmenter's mask (bool) and probability (float32 0..1) of a frame when it was captured."""
        folder = self._frame_folder(frame_id)
        mask = cv2.imread(str(folder / "network.png"), cv2.IMREAD_GRAYSCALE) > 127
        return mask, cv2.imread(str(folder / "probability.png"), cv2.IMREAD_GRAYSCALE).astype(np.float32) / 255.0

    def correct(self, frame_id: str, mask: np.ndarray) -> None:
        folder = self._frame_folder(frame_id)
        shape = cv2.imread(str(folder / "network.png"), cv2.IMREAD_GRAYSCALE).shape
        if mask.shape != shape:
            raise ValueError(f"the corrected mask is {mask.shape[1]}x{mask.shape[0]}, the frame {shape[1]}x{shape[0]}")
        partial = folder / "mask.partial.png"
        _write(partial, mask.astype(np.uint8) * 255)
        os.replace(partial, folder / "mask.png")

    def forget(self, frame_id: str) -> None:
        shutil.rmtree(self._frame_folder(frame_id))

    def _frame_folder(self, frame_id: str) -> Path:
        if frame_id not in self.frames():
            raise FileNotFoundError(f"no taught frame {frame_id!r} for {self.name}")
        return self.frames_dir / frame_id


def _write(path: Path, image: np.ndarray) -> None:
    if not cv2.imwrite(str(path), image):
        raise OSError(f"could not write {path}")
