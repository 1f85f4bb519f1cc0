"""The installed ``forkful`` console script, run as a user would."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

# The script installed beside the interpreter running the tests (a venv's bin/), else PATH.
_BESIDE = Path(sys.executable).with_name("forkful")
FORKFUL = str(_BESIDE) if _BESIDE.is_file() else shutil.which("forkful")


def run_forkful(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    """``forkful ARGS...`` in ``cwd``, its output captured."""
    cmd = [FORKFUL] if FORKFUL else [sys.executable, "-m", "forkful.cli.main"]
    return subprocess.run([*cmd, *args], cwd=cwd, capture_output=True, text=True, timeout=120)
