from __future__ import annotations

import numpy as np

from forkful.robots import load_robot
from forkful.robots.collision import CollisionChecker
from forkful.robots.models.registry import example_robot_data_share

SRDF = example_robot_data_share() / "example-robot-data/robots/ur_description/srdf/ur5.srdf"


def test_ur5_self_table_and_free() -> None:
    robot = load_robot("ur5")
    checker = CollisionChecker(robot, srdf=SRDF)
    assert checker.check(robot.home) is None
    folded = np.array([0.0, -1.57, 2.9, 0.0, 0.0, 0.0])
    assert checker.check(folded).startswith("self_collision:")
    down = robot.home.copy()
    down[1] = 0.3  # shoulder lifted down past the horizontal: the forearm meets the table
    assert checker.check(down).startswith("table:")
    path = np.array([robot.home, robot.home, down, robot.home])
    assert checker.first_collision(path) == (2, checker.check(down))
    assert checker.first_collision(path[:2]) is None


def test_board_moves_with_the_food() -> None:
    """A configuration free with the board far away collides once the board is under it."""
    robot = load_robot("ur5")
    checker = CollisionChecker(robot, srdf=SRDF)
    rng = np.random.default_rng(3)
    for _ in range(5000):
        q = robot.random_configuration(rng)
        wrist = robot.frame_pose(q, "wrist_2_link")[:3, 3]
        if not 0.0 < wrist[2] < 0.06:
            continue
        checker.place_board([wrist[0] + 3.0, wrist[1]])
        if checker.check(q) is not None:
            continue
        checker.place_board(wrist[:2])
        if checker.check(q) is not None:
            assert checker.check(q).startswith("board:")
            return
    raise AssertionError("no low free configuration met the board")


def test_primitive_robots_have_pairs() -> None:
    checker = CollisionChecker(load_robot("kinova_mico"))
    assert len(checker.pair_names) > 10
    assert checker.check(load_robot("kinova_mico").home) is None


def test_the_ur5_fork_collides_with_the_table_and_the_board() -> None:
    from forkful.robots.collision import ToolBox
    from forkful.robots.kinematics.dls import DLSIK
    from forkful.robots.models.utensils import fork_on_flange

    robot = load_robot("ur5")
    fork = CollisionChecker(robot, tool=ToolBox(fork_on_flange()))
    bare = CollisionChecker(robot)
    ik = DLSIK(robot, tolerance=1e-7)

    def flange_down(z: float) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = np.diag([1.0, -1.0, -1.0])  # flange z (the fork) straight down
        T[:3, 3] = [0.5, 0.1, z]
        result = ik.solve(T, np.array([0.0, -1.2, 1.2, -1.57, -1.57, 0.0]))
        assert result.converged
        return result.q

    high, low = flange_down(0.30), flange_down(0.10)  # fork tip 14 cm up / 6 cm under
    assert fork.check(high) is None and bare.check(high) is None
    assert bare.check(low) is None
    assert fork.check(low) == "table:tool"
    fork.place_board([0.5, 0.1])  # its top at z = 0.02 m
    # The prongs (the last 2 cm) may touch it: the tip on the board's top ...
    assert fork.check(flange_down(0.16 + 0.02)) is None
    # ... the fork's body not: pushed 5 mm past its prongs' length into the board.
    assert fork.check(flange_down(0.14 + 0.02 - 0.005)) == "board:tool"


def _every_pair(checker: CollisionChecker, q: np.ndarray) -> bool:
    """Whether any pair touches, each pair asked alone (no AABB tree, no early stop)."""
    import pinocchio as pin

    data = checker._geometry_data()
    pin.updateGeometryPlacements(checker.robot.model, checker.data, checker.geom, data, q)
    return any(pin.computeCollision(checker.geom, data, k)
               for k in range(len(checker.geom.collisionPairs)))


def test_the_aabb_tree_answers_as_every_pair_does() -> None:
    """The broad phase only skips pairs whose boxes are apart: the same answers, on
    random configurations, with the board moved between queries (a stale box would
    miss it)."""
    from forkful.robots.collision import ToolBox
    from forkful.robots.models.utensils import fork_on_flange

    for name, tool in (("ur5", ToolBox(fork_on_flange())), ("kinova_mico", None)):
        robot = load_robot(name)
        checker = CollisionChecker(robot, tool=tool)
        rng = np.random.default_rng(8)
        free = hit = 0
        for k in range(600):
            q = robot.random_configuration(rng)
            tip = robot.fk(q)[:3, 3]
            checker.place_board(tip[:2] if k % 2 else tip[:2] + 3.0)
            expected = _every_pair(checker, q)
            assert checker.collides(q) == expected == (checker.check(q) is not None)
            free, hit = free + (not expected), hit + expected
        assert free > 50 and hit > 50


def test_any_collision_agrees_with_first_collision_on_paths() -> None:
    from forkful.robots.collision import check_order

    robot = load_robot("ur5")
    checker = CollisionChecker(robot)
    rng = np.random.default_rng(1)
    for _ in range(60):
        a, b = robot.random_configuration(rng), robot.home + rng.normal(0, 0.3, 6)
        path = a + np.linspace(0, 1, 40)[:, None] * (b - a)
        first, found = checker.first_collision(path), checker.any_collision(path, hot=(20,))
        assert (first is None) == (found is None)
        if found is not None:
            assert checker.check(path[found[0]]) == found[1]
    order = check_order(40, (20,))
    assert order[0] == 20 and sorted(order.tolist()) == list(range(40))
