"""Per-person profiles on files: the shipped weights until something is kept, keep and restore
swap files (restore twice undoes), taught frames and their corrections."""

from __future__ import annotations

import numpy as np
import pytest

from common.errors import MessageError
from services.segmenter.profiles import Profile, default_profiles_dir


def _profile(tmp_path, name="ada"):
    shipped = tmp_path / "shipped.pt"
    shipped.write_bytes(b"shipped")
    return Profile(tmp_path / "profiles", name, shipped)


def test_a_new_person_uses_the_shipped_weights_and_writes_nothing(tmp_path):
    p = _profile(tmp_path)
    assert p.weights() == tmp_path / "shipped.pt" and not p.uses_taught() and not p.can_restore()
    assert not (tmp_path / "profiles").exists()
    with pytest.raises(FileNotFoundError, match="train first"):
        p.keep()
    with pytest.raises(FileNotFoundError, match="no earlier weights"):
        p.restore()


@pytest.mark.parametrize("name", ["", "../etc", "a b", "x" * 33, "é"])
def test_a_profile_name_is_a_plain_folder_name(tmp_path, name):
    with pytest.raises(MessageError, match="letters, digits"):
        _profile(tmp_path, name)


def test_keep_and_restore_swap_the_weights(tmp_path):
    p = _profile(tmp_path)
    p.folder.mkdir(parents=True)
    p.candidate.write_bytes(b"first")
    p.keep()
    assert p.weights().read_bytes() == b"first" and p.can_restore() and not p.candidate.exists()
    p.restore()
    assert p.weights().read_bytes() == b"shipped"
    p.restore()
    assert p.weights().read_bytes() == b"first"
    p.candidate.write_bytes(b"second")
    p.keep()
    assert p.weights().read_bytes() == b"second"
    p.restore()
    assert p.weights().read_bytes() == b"first"
    p.restore()
    assert p.weights().read_bytes() == b"second"


def test_frames_are_kept_with_their_corrections(tmp_path):
    p = _profile(tmp_path)
    rgb = np.full((6, 8, 3), 90, np.uint8)
    network = np.zeros((6, 8), bool)
    network[1:3] = True
    fid = p.add_frame(7, rgb, np.full((6, 8), 800, np.uint16), np.eye(3), network, (network * 230).astype(np.uint8))
    assert p.frames() == [fid] and p.corrected() == []
    got_rgb, depth, K, mask = p.frame(fid)
    assert (got_rgb == rgb).all() and depth[0, 0] == 800 and (mask == network).all()
    net, probability = p.network(fid)
    assert (net == network).all() and abs(probability[1, 1] - 0.9) < 0.01
    corrected = ~network
    p.correct(fid, corrected)
    assert p.corrected() == [fid] and (p.frame(fid)[3] == corrected).all()
    with pytest.raises(ValueError, match="8x6"):
        p.correct(fid, np.zeros((3, 3), bool))
    with pytest.raises(FileNotFoundError):
        p.correct("nope", corrected)
    p.forget(fid)
    assert p.frames() == []


def test_profiles_live_in_the_data_home():
    assert default_profiles_dir({"XDG_DATA_HOME": "/d"}).as_posix() == "/d/hairbot/profiles"
    assert default_profiles_dir({}).parts[-4:] == (".local", "share", "hairbot", "profiles")
