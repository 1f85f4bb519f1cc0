"""Following tool paths with the compiled DLS: a path the arm made is always followed."""

from __future__ import annotations

import numpy as np
import pytest

from forkful.robots import load_robot
from forkful.robots.kinematics.chain_follow import follow_chain
from forkful.robots.kinematics.chain_ik import Chain
from forkful.robots.kinematics.ur_ik import FOLLOW_JUMP, FOLLOW_OK, FOLLOW_UNREACHABLE
from forkful.robots.models.utensils import default_utensil


def _made_path(robot, rng, n: int = 60) -> np.ndarray:
    """A smooth joint path inside the limits, as an arm moved by hand makes."""
    mid = (robot.lower + robot.upper) / 2
    span = np.minimum(robot.upper - robot.lower, 2 * np.pi) / 2
    q0 = mid + rng.uniform(-0.5, 0.5, robot.dof) * span
    q1 = np.clip(q0 + rng.uniform(-0.6, 0.6, robot.dof), robot.lower, robot.upper)
    s = 0.5 - 0.5 * np.cos(np.linspace(0, np.pi, n))
    return q0 + s[:, None] * (q1 - q0)


@pytest.mark.parametrize("name", ["kinova_mico", "niryo_one", "pepper_left_arm"])
def test_a_path_the_arm_made_is_followed_to_the_end(name: str) -> None:
    robot = load_robot(name)
    chain = Chain.from_robot(robot, default_utensil(name))
    rng = np.random.default_rng(2)
    qs = [_made_path(robot, rng) for _ in range(6)]
    T = np.array([[chain.fk(q) for q in path] for path in qs])
    seeds = np.array([[path[0]] for path in qs])  # its own start
    paths, status, where, owner, starts, n_starts = follow_chain(
        chain, T, seeds, np.ones(len(qs), dtype=np.int64), max_step=0.5)
    assert np.all(status == FOLLOW_OK), (status, where)
    assert owner.tolist() == list(range(len(qs))) and np.all(n_starts == 1)
    for path, made, target in zip(paths, qs, T, strict=True):
        got = np.array([chain.fk(q) for q in path])
        np.testing.assert_allclose(got[:, :3, 3], target[:, :3, 3], atol=1e-5)
        assert np.all(np.einsum("ij,ij->i", got[:, :3, 0], target[:, :3, 0]) > 1 - 1e-9)
        if not chain.free_roll:  # six joints: the very path it made
            np.testing.assert_allclose(path, made, atol=1e-4)
    np.testing.assert_allclose(starts[:, 0], paths[:, 0])


def test_beyond_reach_and_jumps_are_reported_where_they_happen() -> None:
    robot = load_robot("kinova_mico")
    chain = Chain.from_robot(robot, default_utensil("kinova_mico"))
    path = _made_path(robot, np.random.default_rng(4))
    T = np.array([chain.fk(q) for q in path])
    far = T.copy()
    far[30:, 0, 3] += 5.0  # out of reach from waypoint 30
    jumpy = T.copy()
    jumpy[20:] = np.array([chain.fk(path[-1] + 1.5 * np.sign(path[-1])) for _ in path[20:]])
    seeds = np.array([[path[0]], [path[0]]])
    _, status, where, *_ = follow_chain(chain, np.array([far, jumpy]), seeds,
                                        np.array([1, 1]), max_step=0.5)
    assert status[0] == FOLLOW_UNREACHABLE and where[0] == 30
    assert status[1] in (FOLLOW_JUMP, FOLLOW_UNREACHABLE) and where[1] == 20


def test_distinct_starts_only() -> None:
    robot = load_robot("niryo_one")
    chain = Chain.from_robot(robot)
    path = _made_path(robot, np.random.default_rng(6))
    T = np.array([[chain.fk(q) for q in path]])
    seeds = np.array([[path[0], path[0] + 1e-4, path[0] - 1e-4]])
    paths, status, *_, n_starts = follow_chain(chain, T, seeds, np.array([3]), max_step=0.5)
    assert n_starts[0] == 1 and len(paths) == 1 and status[0] == FOLLOW_OK
