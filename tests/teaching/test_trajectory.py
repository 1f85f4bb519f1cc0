from __future__ import annotations

import numpy as np
import pytest

from forkful.errors import ForkfulError, TrajectoryError
from forkful.robots import UnknownRobotError
from forkful.teaching.trajectory import Source, Trajectory


def _traj(**kw) -> Trajectory:
    n = kw.pop("n", 10)
    base = {"times": np.arange(n) * 0.1, "positions": np.zeros((n, 2))}
    base.update(kw)
    return Trajectory(**base)


def test_valid_trajectory_has_its_fields_and_is_read_only() -> None:
    t = _traj(names=("a", "b"), source="kinesthetic", space="task", name="demo")
    assert (t.n, t.dof, t.names, t.source) == (10, 2, ("a", "b"), Source.KINESTHETIC)
    assert t.duration == pytest.approx(0.9)
    with pytest.raises(ValueError):
        t.positions[0, 0] = 1.0
    with pytest.raises(ValueError):
        t.times[0] = 1.0


def test_default_names() -> None:
    assert _traj().names == ("q0", "q1")
    assert _traj(space="task").names == ("x0", "x1")


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"positions": [[0.0, np.nan]] + [[0.0, 0.0]] * 9}, r"positions\[0\]\[1\] is nan"),
        ({"positions": [[np.inf, 0.0]] * 10}, "finite"),
        ({"times": [0, 0.1, 0.1, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]}, "strictly increasing"),
        ({"times": [0, 0.2, 0.1, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]}, "strictly increasing"),
        ({"times": [0, np.nan, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]}, "finite"),
        ({"n": 3}, "at least 4 samples"),
        ({"positions": np.zeros((9, 2))}, "9 rows but there are 10 times"),
        ({"positions": [[0.0, 1.0]] * 9 + [[0.0]]}, "table of numbers"),
        ({"names": ("a",)}, "1 names for 2 columns"),
        ({"names": ("a", "a")}, "unique"),
        ({"space": "cartesian"}, "choose one of: joint, task"),
        ({"source": "dream"}, "choose one of: kinesthetic, upload, generated, retargeted"),
        ({"times": "abc"}, "times must be numbers"),
    ],
)
def test_bad_input_raises_a_clear_error(changes: dict, message: str) -> None:
    with pytest.raises(TrajectoryError, match=message):
        _traj(**changes)


def test_robot_checks() -> None:
    with pytest.raises(UnknownRobotError, match="choose one of: kinova_mico"):
        _traj(robot="r2d2")
    with pytest.raises(TrajectoryError, match="has 5 joints"):
        _traj(robot="pepper_left_arm")
    with pytest.raises(TrajectoryError, match="do not match"):
        _traj(robot="pepper_left_arm", positions=np.zeros((10, 5)), names=tuple("abcde"))
    ok = _traj(robot="pepper_left_arm", positions=np.zeros((10, 5)))
    assert ok.names[0] == "LShoulderPitch"
    # Task-space paths may belong to a robot without matching its joints.
    assert _traj(robot="ur5", space="task").robot == "ur5"
    assert isinstance(TrajectoryError("x"), ForkfulError)


def test_resample_to_rate_and_count() -> None:
    t = np.array([0.0, 0.05, 0.3, 0.31, 1.0])
    y = np.column_stack([2 * t + 1, -t])
    traj = Trajectory(t, y)
    r = traj.resample(rate_hz=10)
    np.testing.assert_allclose(r.times, np.arange(11) / 10)
    np.testing.assert_allclose(r.positions[:, 0], 2 * r.times + 1)  # linear data stays exact
    r = traj.resample(n=7, method="cubic")
    assert r.n == 7 and r.times[0] == 0.0 and r.times[-1] == 1.0
    np.testing.assert_allclose(np.diff(r.times), 1 / 6)
    np.testing.assert_allclose(r.positions[:, 1], -r.times, atol=1e-12)
    with pytest.raises(TrajectoryError, match="exactly one"):
        traj.resample()
    with pytest.raises(TrajectoryError, match="at least 4"):
        traj.resample(rate_hz=2)
    with pytest.raises(TrajectoryError, match="choose one of: linear, cubic"):
        traj.resample(n=5, method="quintic")


def test_dict_roundtrip_and_replace() -> None:
    t = _traj(names=("a", "b"), robot=None, source="upload", name="x", meta={"k": 1})
    back = Trajectory.from_dict(t.to_dict())
    np.testing.assert_array_equal(back.positions, t.positions)
    assert (back.names, back.source, back.name, back.meta) == (t.names, t.source, "x", {"k": 1})
    moved = t.replace(positions=np.ones((10, 2)))
    assert moved.names == t.names and float(moved.positions.sum()) == 20.0
    assert t.rebased().times[0] == 0.0
    with pytest.raises(TrajectoryError, match="missing times, positions"):
        Trajectory.from_dict({})
