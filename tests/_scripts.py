"""Running a repository script as a user would: its own process, this interpreter."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def run_script(path: str, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """``python REPO/path args...`` with its output captured as text."""
    return subprocess.run(
        [sys.executable, str(REPO / path), *args], capture_output=True, text=True, timeout=timeout
    )
