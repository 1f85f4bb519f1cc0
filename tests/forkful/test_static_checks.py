"""The tools a new developer opens first can read the package: import-linter sees every
module and holds the floors, pyright resolves ``forkful.*`` and its errors only shrink."""

from __future__ import annotations

import collections
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
BASELINE = REPO / "tests" / "pyright-baseline.json"


def _lint_imports(cwd: Path, pythonpath: Path | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(pythonpath)} if pythonpath else None
    return subprocess.run([str(BIN / "lint-imports"), "--config", str(REPO / "pyproject.toml"),
                           "--no-cache"], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=600)


def test_the_floors_hold_and_the_linter_sees_every_module() -> None:
    out = _lint_imports(REPO)
    assert out.returncode == 0, out.stdout[-4000:]
    modules = len(list((REPO / "forkful").rglob("*.py")))
    assert f"Analyzed {modules} files" in out.stdout, out.stdout[-2000:]
    assert "0 broken" in out.stdout


@pytest.mark.parametrize(("room", "planted"), [
    ("teaching/psps.py", "import forkful.server.app"),          # the algorithms reach up
    ("server/services/skill_service.py", "import forkful.server.api.deps"),
    ("teaching/costs.py", "import forkful.perception.camera"),  # two rooms of one floor
    ("cli/plate.py", "import forkful.web.studio.studio"),        # only the studio's commands
])
def test_a_planted_upward_import_breaks_the_check(tmp_path: Path, room: str,
                                                   planted: str) -> None:
    copy = tmp_path / "forkful"
    shutil.copytree(REPO / "forkful", copy, ignore=shutil.ignore_patterns("__pycache__"))
    target = copy / room
    target.write_text(target.read_text() + f"\n{planted}  # planted\n")
    out = _lint_imports(tmp_path, pythonpath=tmp_path)
    assert out.returncode != 0, out.stdout[-3000:]
    assert "BROKEN" in out.stdout and planted.split()[1] in out.stdout, out.stdout[-3000:]


def _pyright(*args: str) -> dict:
    out = subprocess.run([str(BIN / "pyright"), "--outputjson", *args], cwd=REPO,
                         capture_output=True, text=True, timeout=900)
    assert out.stdout.strip().startswith("{"), out.stderr[-2000:]
    return json.loads(out.stdout)


def test_pyright_errors_only_shrink() -> None:
    report = _pyright()
    assert report["summary"]["filesAnalyzed"] == len(list((REPO / "forkful").rglob("*.py")))
    now: collections.Counter[str] = collections.Counter()
    for d in report["generalDiagnostics"]:
        if d["severity"] == "error":
            path = Path(d["file"]).resolve().relative_to(REPO).as_posix()
            now[f"{path}::{d.get('rule', 'error')}"] += 1
    allowed = json.loads(BASELINE.read_text())["errors"]
    grown = {k: (allowed.get(k, 0), n) for k, n in now.items() if n > allowed.get(k, 0)}
    new = [f"{d['file']}:{d['range']['start']['line'] + 1}: {d['message']}"
           for d in report["generalDiagnostics"] if d["severity"] == "error"
           and Path(d["file"]).resolve().relative_to(REPO).as_posix() + "::"
           + d.get("rule", "error") in grown]
    assert not grown, "new pyright errors (baseline, now):\n" + "\n".join(
        [f"{k}: {v}" for k, v in grown.items()] + new[:40])
    shrunk = {k: (n, now.get(k, 0)) for k, n in allowed.items() if now.get(k, 0) < n}
    assert not shrunk, ("fewer pyright errors than tests/pyright-baseline.json holds: lower "
                        "these counts there (baseline, now): " + json.dumps(shrunk))


def test_pyright_reads_forkful_from_the_repository_root(tmp_path: Path) -> None:
    scratch = tmp_path / "scratch.py"
    scratch.write_text("from forkful.teaching.psps import DeltaSearch\n"
                       "from forkful.robots.models.registry import load_robot\n\n"
                       "search = DeltaSearch(delta0='five')\n"
                       "reveal_type(load_robot)\n")
    report = _pyright(str(scratch))
    messages = [d for d in report["generalDiagnostics"] if d["file"] == str(scratch)]
    assert not any(d.get("rule") == "reportMissingImports" for d in messages), messages
    wrong = [d for d in messages if d.get("rule") == "reportArgumentType"]
    assert wrong and "delta0" in wrong[0]["message"], messages
    revealed = [d["message"] for d in messages if d["severity"] == "information"]
    assert revealed and "RobotModel" in revealed[0], messages
