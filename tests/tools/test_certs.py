"""`hairbot certs`: an existing authority is refused without --force, kept with --keep (a container's later starts)."""

from __future__ import annotations

import subprocess

from tests.conftest import REPO, hairbot


def _certs(folder, *flags: str) -> subprocess.CompletedProcess:
    return subprocess.run(hairbot("certs", str(folder), *flags), cwd=REPO, capture_output=True, text=True, timeout=60)


def test_an_existing_authority_is_refused_kept_or_replaced(tmp_path):
    assert _certs(tmp_path, "--keep").returncode == 0  # an empty folder: made
    first = (tmp_path / "ca.pem").read_bytes()
    refused = _certs(tmp_path)
    assert refused.returncode == 2 and "--force" in refused.stderr
    kept = _certs(tmp_path, "--keep")
    assert kept.returncode == 0 and "kept" in kept.stdout and (tmp_path / "ca.pem").read_bytes() == first
    assert _certs(tmp_path, "--force").returncode == 0 and (tmp_path / "ca.pem").read_bytes() != first
    assert oct((tmp_path / "arm_jaco-key.pem").stat().st_mode & 0o777) == "0o600"
