"""Workspace maps of the arms without a closed form: plausible, and never missing a
cell that many random IK seeds find feasible."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from forkful.teaching.formats.trajectory_io import load_trajectory
from forkful.teaching.worlds.synthetic import fork_pickup
from forkful.transfer.retarget import Transfer, TransferConfig
from forkful.transfer.workspace import compute_maps, reachable_extent
from forkful.transfer.workspace_reference import ReferenceMap, sample_cells

RECORDED = (Path(__file__).resolve().parents[3] / "shared" / "data" / "demonstrations"
            / "niryo_one" / "acquire_tomato.txt")
CONFIG = TransferConfig(rotations=8)


def _pickup(robot: str):
    if robot != "niryo_one":
        return fork_pickup()
    if not RECORDED.is_file():
        pytest.skip("the Niryo One's recorded pickup is in ../shared/data, absent here")
    return load_trajectory(RECORDED, kind="pose", arm=1)


@pytest.fixture(scope="module", params=["kinova_mico", "niryo_one", "pepper_left_arm"])
def arm(request):
    robot = request.param
    poses = _pickup(robot)
    transfer = Transfer(robot, CONFIG)
    extent = reachable_extent(transfer)
    maps = compute_maps(robot, poses, extent=extent, resolution=0.05, config=CONFIG,
                        workers=1, progress=False)
    return robot, poses, transfer, extent, maps


def test_the_map_is_plausible_for_the_reach(arm) -> None:
    robot, _, transfer, extent, maps = arm
    assert extent <= 2.2  # none of these arms reaches a metre across the table
    X, Y = np.meshgrid(maps.xs, maps.ys)
    feasible = np.isfinite(maps.cost_with)
    assert feasible.sum() >= 4, f"{robot}: no feasible cell"
    reach = transfer._chain.reach + np.linalg.norm(transfer.T_tip_flange[:3, 3])
    assert np.hypot(X, Y)[feasible].max() <= reach
    assert np.all(feasible[np.isfinite(maps.cost_without)])  # rotation never loses a cell
    area = maps.stats()["with_rotation"]["feasible_area_m2"]
    assert 0 < area < np.pi * reach**2


def test_no_cell_the_reference_finds_is_called_unreachable(arm) -> None:
    robot, poses, _, extent, maps = arm
    reference = ReferenceMap(Transfer(robot, CONFIG), seeds=32)
    X, Y = np.meshgrid(maps.xs, maps.ys)
    agree = 0
    for k in sample_cells(maps, 4, extent / 2, np.random.default_rng(0)):
        ref = reference.cell(poses, np.array([X.flat[k], Y.flat[k]]))
        if ref.cost_with is not None:
            assert np.isfinite(maps.cost_with.flat[k]), (robot, ref.xy)
            agree += 1
        if ref.cost_without is not None:
            assert np.isfinite(maps.cost_without.flat[k]), (robot, ref.xy)
    assert agree >= 1  # the reference found something where the map did


def test_a_single_transfer_agrees_with_its_map_cell(arm) -> None:
    """Two paths to one result: the map's cell (seeded from its neighbours) and a
    transfer there alone (its own seeds) find the same feasibility."""
    robot, poses, transfer, _, maps = arm
    X, Y = np.meshgrid(maps.xs, maps.ys)
    feasible = np.flatnonzero(np.isfinite(maps.cost_with))
    for k in feasible[:: max(1, len(feasible) // 4)][:4]:
        alone = transfer.transfer(poses, np.array([X.flat[k], Y.flat[k]]))
        assert alone.best is not None, (robot, X.flat[k], Y.flat[k])
