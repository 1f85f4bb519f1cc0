from __future__ import annotations

import numpy as np

from forkful.teaching.trajectory import Trajectory
from forkful.teaching.worlds import rice_world as world


def _path(points: list[tuple[float, float]], n: int = 200) -> Trajectory:
    pts = np.array(points, dtype=float)
    s = np.linspace(0, len(pts) - 1, n)
    xy = np.column_stack([np.interp(s, np.arange(len(pts)), pts[:, k]) for k in range(2)])
    return Trajectory(np.arange(n) / 60.0, xy, ("x", "y"), space="task")


def test_demonstration_is_544_mouse_points_that_succeed() -> None:
    demo = world.demonstration()
    assert demo.n == 544 and demo.dof == 2
    np.testing.assert_array_equal(demo.positions, np.round(demo.positions))
    assert demo.positions[:, 0].min() >= 0 and demo.positions[:, 0].max() <= world.WIDTH
    np.testing.assert_array_equal(demo.positions[0], world.START)
    assert world.RiceTeacher().judge(demo).success
    np.testing.assert_array_equal(world.demonstration().positions, demo.positions)  # seeded


def test_teacher_fails_a_straight_shortcut_through_a_bowl() -> None:
    verdict = world.RiceTeacher().judge(_path([world.START, (600, 95), (200, 95), world.END]))
    assert not verdict.success
    assert any("hit a bowl" in r for r in verdict.reasons)
    assert verdict.failure_intervals


def test_teacher_fails_a_path_that_skips_the_rice() -> None:
    path = _path([world.START, (400, 330), (200, 330), (200, 95), world.END])
    verdict = world.RiceTeacher().judge(path)
    assert verdict.reasons == ["never reached the rice"]
    (t0, t1), = verdict.failure_intervals
    assert t0 <= t1


def test_teacher_fails_a_path_into_the_table() -> None:
    verdict = world.RiceTeacher().judge(_path([world.START, (400, 20), world.END]))
    assert any("hit the table" in r for r in verdict.reasons)


def test_green_must_come_after_the_rice() -> None:
    path = _path([world.START, (400, 330), (200, 330), (200, 95), (200, 330), (600, 330),
                  (600, 95), (600, 330)])
    verdict = world.RiceTeacher().judge(path)
    assert verdict.reasons == ["never reached the green deposit area after the rice"]


def test_geometry_helpers() -> None:
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    np.testing.assert_array_equal(world.inside(np.array([[0.5, 0.5], [2, 0.5]]), square),
                                  [True, False])
    walls = np.array([[[0.0, -1.0], [0.0, 1.0]]])
    hits = world.segment_hits(np.array([[-1, 0], [1, 0], [2, 0]], dtype=float), walls)
    np.testing.assert_array_equal(hits, [True, False])
