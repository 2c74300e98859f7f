"""`hairbot bench ui --clicks N`: too few clicks is refused before anything starts."""

from __future__ import annotations

import subprocess

from tests.conftest import REPO, hairbot


def test_too_few_clicks_is_refused_with_the_reason():
    done = subprocess.run(hairbot("bench", "ui", "--clicks", "2"), cwd=REPO, capture_output=True, text=True, timeout=120)
    assert done.returncode == 1 and "--clicks must be at least 3, got 2" in done.stderr, done.stderr
