"""The results the issue asks for: 20 seeded layouts of 6 slices, with the rotation
search and with only the recorded heading (thesis Figs. 5.5 and 5.6 as task success)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from forkful.plating.evaluation import evaluate
from forkful.plating.plating_config import PlatingConfig

FORKFUL = Path(sys.executable).with_name("forkful")


@pytest.fixture(scope="module")
def results() -> dict[bool, dict]:
    return {rotate: evaluate(PlatingConfig(slices=6, seed=0, rotation=rotate), 20, workers=2)
            for rotate in (True, False)}


def test_rotation_search_shows_as_task_success(results) -> None:
    turned, recorded = results[True], results[False]
    print(json.dumps({k: {n: v for n, v in r.items() if n != "runs"}
                      for k, r in (("with_rotation", turned), ("as_recorded", recorded))}))
    assert turned["slices"] == recorded["slices"] == 120
    assert turned["success_rate"] >= 0.9
    assert turned["success_rate"] - recorded["success_rate"] >= 0.25
    # As recorded, the slices lost are the ones no rotation 0 reaches: skipped, with codes.
    assert sum(recorded["skipped"].values()) >= 0.8 * (recorded["slices"] - recorded["placed"])
    assert set(recorded["skipped"]) <= {"unreachable", "joint_jump", "joint_limits",
                                        "velocity", "self_collision", "table", "board"}


def test_placement_is_within_a_slice_radius(results) -> None:
    for r in results.values():
        assert r["placement_error_mm"]["median"] < 8.0
        assert r["placement_error_mm"]["max"] < 30.0  # under a slice's radius
        assert 10.0 < r["seconds_per_slice"] < 120.0


def test_the_cli_prints_the_json_the_issue_names(tmp_path: Path) -> None:
    out = subprocess.run([str(FORKFUL), "plate", "--slices", "2", "--layouts", "1",
                          "--no-rotation", "--seed", "1", "--json", "--workers", "1",
                          "--plot", str(tmp_path / "p.png")],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert set(data) == {"layouts", "slices", "placed", "success_rate", "placement_error_mm",
                         "seconds_per_slice", "rotation", "skipped"}
    assert data["layouts"] == 1 and data["slices"] == 2 and data["rotation"] is False
    assert set(data["placement_error_mm"]) == {"median", "max"}
    assert (tmp_path / "p.png").stat().st_size > 1000
    bad = subprocess.run([str(FORKFUL), "plate", "--slices", "40"], capture_output=True,
                         text=True, timeout=60)
    assert bad.returncode == 2 and "--slices must be 1 to 8" in bad.stderr
