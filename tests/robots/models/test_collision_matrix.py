"""The allowed-collision matrices, and the audit every model must pass: its home pose and
the real recordings of its arm are free of self-collision, in coal and in PyBullet."""

from __future__ import annotations

import numpy as np
import pytest

from forkful.robots.collision import CollisionChecker
from forkful.robots.models import collision_matrix
from forkful.robots.models.registry import load_robot, robot_names
from forkful.robots.simulation.safety import SafetyChecker, SafetyConfig
from forkful.teaching.formats.trajectory_io import load_trajectory

JOINT_RECORDINGS = ["scoop_yogurt.txt", "deposit_yogurt.txt", "wash_spoon.txt"]


@pytest.mark.parametrize("name", robot_names())
def test_committed_matrices_are_current(name: str) -> None:
    """The SRDF files are exactly what ``python -m forkful.robots.models.build`` writes."""
    model = load_robot(name)
    expected = collision_matrix.to_srdf(model, collision_matrix.generate(model))
    assert collision_matrix.srdf_path(model).read_text() == expected


@pytest.mark.parametrize("name", robot_names())
def test_every_arm_is_free_at_home_and_keeps_real_collisions(name: str) -> None:
    model = load_robot(name)
    pairs = collision_matrix.generate(model)
    reasons = {p.reason for p in pairs}
    assert reasons <= {"Adjacent", "Default", "Always", "Never"}
    disabled = collision_matrix.disabled_pairs(model)
    checker = CollisionChecker(model, scene=False)
    assert checker.check(model.home) is None, name
    # Not everything is disabled: some link pairs of every arm can really collide.
    assert checker.pair_names, name
    assert all(frozenset(p) not in disabled for p in
               ((a.rsplit("_", 1)[0], b.rsplit("_", 1)[0]) for a, b in checker.pair_names))
    sim = SafetyChecker(name, SafetyConfig())
    try:
        t = np.arange(20) / 10.0
        assert sim.check(t, np.tile(model.home, (20, 1))).ok, name
    finally:
        sim.close()


def test_a_folded_niryo_still_collides() -> None:
    """The matrix must not hide real self-collisions: the spoon folded into the arm."""
    model = load_robot("niryo_one")
    checker = CollisionChecker(model, scene=False)
    rng = np.random.default_rng(1)
    hits = sum(checker.check(model.random_configuration(rng)) is not None for _ in range(400))
    assert hits > 0


@pytest.mark.parametrize("file", JOINT_RECORDINGS)
def test_the_real_niryo_recordings_do_not_collide_with_themselves(shared_data, file) -> None:
    demo = load_trajectory(shared_data / "demonstrations" / "niryo_one" / file,
                           robot="niryo_one")
    model = load_robot("niryo_one")
    coal_checker = CollisionChecker(model, scene=False)
    assert coal_checker.first_collision(demo.positions) is None
    sim = SafetyChecker("niryo_one", SafetyConfig())
    try:
        own = {c for c in sim.allowance(demo.times, demo.positions).contacts
               if c.startswith("self:")}
        assert own == set(), own
    finally:
        sim.close()
