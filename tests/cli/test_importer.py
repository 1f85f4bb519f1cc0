"""``forkful import`` of a person's instrumented-fork CSV: placed on the arm as the
upload places it, options that do not apply refused."""

from __future__ import annotations

import json
from pathlib import Path

from server_process import run_cli


def test_a_persons_fork_csv_is_imported_onto_the_ur5(tmp_path: Path, shared_data: Path) -> None:
    fork = shared_data / "demonstrations/human_fork/subject11_potato_salad_1.csv"
    out = run_cli("import", str(fork), "--robot", "ur5", "--start", "1.0", "--end", "3.2",
                  "--data-dir", str(tmp_path / "data"), "--json", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    stored = json.loads(out.stdout)
    assert stored["robot"] == "ur5" and stored["samples"] > 10
    assert 2.2 < stored["duration"] < 2.2 * 20  # slowed for the arm, at most 20×
    listed = run_cli("import", str(fork), "--robot", "ur5", "--topic", "/x",
                     "--data-dir", str(tmp_path / "data"), cwd=tmp_path)
    assert listed.returncode != 0 and "not for a person's fork recording: --topic" in listed.stderr
    far = run_cli("import", str(fork), "--robot", "ur5", "--start", "1", "--end", "3.2",
                  "--food", "3", "3", "--data-dir", str(tmp_path / "data"), cwd=tmp_path)
    assert far.returncode != 0 and "at food (3, 3) m" in far.stderr
