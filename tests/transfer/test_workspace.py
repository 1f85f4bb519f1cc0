from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from forkful.teaching.worlds.synthetic import fork_pickup
from forkful.transfer.workspace import compute_maps, plot_maps

FORKFUL = Path(sys.executable).with_name("forkful")


@pytest.fixture(scope="module")
def maps():
    return compute_maps("ur5", fork_pickup(), extent=1.6, resolution=0.1, workers=2,
                        progress=False)


def test_rotation_never_shrinks_the_feasible_set(maps) -> None:
    without, with_ = np.isfinite(maps.cost_without), np.isfinite(maps.cost_with)
    assert without.sum() > 50
    assert np.all(with_[without])
    both = without & with_
    assert np.all(maps.cost_with[both] <= maps.cost_without[both] + 1e-12)
    assert with_.sum() > without.sum()


def test_rotated_map_is_symmetric_about_the_base(maps) -> None:
    cv_with, cv_without = maps.symmetry_cv(maps.cost_with), maps.symmetry_cv(maps.cost_without)
    assert cv_with < 0.05  # what 2π/16 steps allow
    assert cv_with < cv_without / 3


def test_behind_the_base_is_rescued_by_rotation(maps) -> None:
    j, i = maps.cell(-0.35, 0.05)
    assert "self_collision" in maps.reasons_without[j][i].split(",")
    assert np.isnan(maps.cost_without[j, i]) and np.isfinite(maps.cost_with[j, i])


def test_stats_and_plot(maps, tmp_path: Path) -> None:
    stats = maps.stats()
    assert 0 < stats["without_rotation"]["feasible_area_m2"] < stats["with_rotation"][
        "feasible_area_m2"] <= 1.6**2
    assert 0 < stats["rescued_fraction"] <= 1 and stats["mean_saving"] > 0
    png = plot_maps(maps, tmp_path / "maps.png")
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_workspace_cli_json(tmp_path: Path) -> None:
    out = subprocess.run([str(FORKFUL), "workspace", "--resolution", "0.2", "--rotations", "8",
                          "--json", "--plot", str(tmp_path / "w.png")],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert set(data) >= {"without_rotation", "with_rotation", "rescued_fraction",
                         "mean_saving", "seconds"}
    assert set(data["with_rotation"]) == {"feasible_area_m2", "mean_cost", "symmetry_cv"}
    assert (tmp_path / "w.png").is_file()
    assert "workspace rows" in out.stderr  # the progress bar


def test_transfer_cli_writes_a_joint_trajectory(tmp_path: Path) -> None:
    out = subprocess.run([str(FORKFUL), "transfer", "--food", "-0.35", "0", "--out",
                          str(tmp_path / "q.json")], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "rotation" in out.stdout
    data = json.loads((tmp_path / "q.json").read_text())
    assert data["robot"] == "ur5" and data["source"] == "retargeted"
    refused = subprocess.run([str(FORKFUL), "transfer", "--food", "-0.35", "0",
                              "--no-rotation"], capture_output=True, text=True, timeout=120)
    assert refused.returncode == 1 and "self_collision" in refused.stdout
