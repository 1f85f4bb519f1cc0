"""Which of Forkful's numba kernels a process has loaded, for tests that run in a fresh
process (``run_fresh``): a kernel is loaded (from numba's cache, or compiled) the first
time it is called with each set of argument types."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from numba.core.registry import CPUDispatcher

TESTS = Path(__file__).resolve().parent


def loaded() -> dict[str, int]:
    """Each kernel of the imported ``forkful`` modules: how many versions it has loaded."""
    return {f"{module.__name__}.{name}": len(value.overloads)
            for module in list(sys.modules.values())
            if getattr(module, "__name__", "").startswith("forkful.")
            for name, value in vars(module).items() if isinstance(value, CPUDispatcher)}


def run_fresh(code: str, *args: str) -> dict:
    """Run ``code`` in a new Python process (``loaded`` and ``sys.argv`` in reach) and
    return the JSON it prints last."""
    prelude = f"import sys; sys.path.append({str(TESTS)!r}); from numba_kernels import loaded\n"
    out = subprocess.run([sys.executable, "-c", prelude + code, *args], capture_output=True,
                         text=True, timeout=300, cwd=TESTS.parent)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def new_loads(before: dict[str, int], after: dict[str, int]) -> dict[str, int]:
    """The kernels that loaded a version between two ``loaded()`` counts."""
    return {k: v - before.get(k, 0) for k, v in after.items() if v != before.get(k, 0)}
