"""Compiling a stand-in shared library with gcc; the test needing it is skipped where gcc is missing."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest


def compile_shared_library(source: Path, library: Path, *flags: str) -> Path:
    """gcc -shared -fPIC FLAGS -o LIBRARY SOURCE; LIBRARY."""
    if shutil.which("gcc") is None:
        pytest.skip(f"gcc is needed to build {Path(source).name}")
    subprocess.run(["gcc", "-shared", "-fPIC", *flags, "-o", str(library), str(source)], check=True, capture_output=True)
    return Path(library)
