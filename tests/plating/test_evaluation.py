"""The results the issue asks for: seeded layouts of 6 slices (12 here, 20 in its closing
note), with the rotation search and with only the recorded heading (thesis Figs. 5.5 and
5.6 as task success)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from forkful.plating.evaluation import evaluate
from forkful.plating.plating_config import PlatingConfig

FORKFUL = Path(sys.executable).with_name("forkful")
#: Seeded layouts per run in CI: 12 of the 20 the issue measured (its closing note has the
#: 20-layout figures), to keep the whole suite within its 30 minutes.
LAYOUTS = 12


@pytest.fixture(scope="module")
def results() -> dict[bool, dict]:
    return {rotate: evaluate(PlatingConfig(slices=6, seed=0, rotation=rotate), LAYOUTS, workers=2)
            for rotate in (True, False)}


def test_rotation_search_shows_as_task_success(results) -> None:
    turned, recorded = results[True], results[False]
    print(json.dumps({k: {n: v for n, v in r.items() if n != "runs"}
                      for k, r in (("with_rotation", turned), ("as_recorded", recorded))}))
    assert turned["slices"] == recorded["slices"] == 6 * LAYOUTS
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
                         "seconds_per_slice", "rotation", "skipped", "attempts",
                         "not_placed", "runs"}
    assert data["attempts"]["placed"] == data["placed"]
    assert data["layouts"] == 1 and data["slices"] == 2 and data["rotation"] is False
    assert set(data["placement_error_mm"]) == {"median", "max"}
    assert (tmp_path / "p.png").stat().st_size > 1000
    bad = subprocess.run([str(FORKFUL), "plate", "--slices", "40"], capture_output=True,
                         text=True, timeout=60)
    assert bad.returncode == 2 and "--slices must be 1 to 8" in bad.stderr


def test_every_pickup_is_counted_and_time_per_slice_is_none_without_a_slice(
        shared_data: Path) -> None:
    """Issue 30, finding 6: a held-out pickup placed 0 of 2, one slice missed 4 times and
    counted nowhere, and the time per slice read 1.64 s. The real deposit recording as
    the pickup comes up empty every time: each miss is counted, and there is no time per
    slice placed."""
    from forkful.plating.evaluation import run_layout, summarize
    from forkful.plating.pickup import pickup_from_poses
    from forkful.teaching.formats.trajectory_io import load_trajectory

    poses = load_trajectory(shared_data / "demonstrations/niryo_one/deposit_tomato.txt",
                            kind="pose", arm=1)
    run = run_layout(PlatingConfig(slices=2, seed=0, max_misses=1), pickup_from_poses(poses))
    assert run["placed"] == 0 and run["outcomes"]["missed"] >= 2
    assert sum(run["outcomes"].values()) == len(run["reasons"])  # every attempt, once
    assert all(r.startswith(("missed:", "dropped:", "skipped:")) for r in run["reasons"])
    summary = summarize([run], rotation=True)
    assert summary["seconds_per_slice"] is None
    assert summary["attempts"] == run["outcomes"]
    assert summary["not_placed"]["missed: nothing on the fork after the lift"] >= 2


def test_a_pickup_that_plans_nowhere_is_refused_before_the_run(shared_data: Path) -> None:
    """The held-out pickup skipped both slices with joint jumps; a pickup that plans at
    no place on the board now says so, with every place and reason, before a run."""
    file = shared_data / "demonstrations/niryo_one/short_fork_stab.txt"
    out = subprocess.run([str(FORKFUL), "plate", "--slices", "2", "--pickup", str(file),
                          "--quiet"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 2
    assert "cannot be carried to the UR5 anywhere on the board" in out.stderr
    assert "at (0.550, -0.300) m:" in out.stderr and "joint_jump" in out.stderr
