"""The compiled path judge gives what the plain numpy checks give."""

from __future__ import annotations

import numpy as np

from forkful.robots import load_robot
from forkful.robots.kinematics import path_limits


def _numpy_judge(q, dt, lower, upper, vlimit):
    """The checks written with numpy, as the transfer had them."""
    lo, hi = q.min(axis=1), q.max(axis=1)
    k_min = np.ceil((lower - lo) / (2 * np.pi) - 1e-12)
    k_max = np.floor((upper - hi) / (2 * np.pi) + 1e-12)
    ok = k_min <= k_max
    k = np.clip(np.round(-(lo + hi) / 2 / (2 * np.pi)), k_min, k_max)
    q = q + 2 * np.pi * np.where(ok, k, 0.0)[:, None, :]
    step = np.diff(q, axis=1)
    fast = np.abs(step) / dt[None, :, None] > vlimit
    code = np.where(~ok.all(axis=1), path_limits.OUT_OF_LIMITS,
                    np.where(fast.any(axis=(1, 2)), path_limits.TOO_FAST, path_limits.WITHIN))
    cost = np.where(code == path_limits.WITHIN,
                    np.sum(np.linalg.norm(step, axis=2), axis=1), np.inf)
    return q, code, cost


def test_same_verdicts_shifts_and_costs_as_numpy() -> None:
    rng = np.random.default_rng(0)
    for name in ("ur5", "kinova_mico", "niryo_one"):
        robot = load_robot(name)
        n = 50
        dt = np.full(n - 1, 0.1)
        start = rng.uniform(np.maximum(robot.lower, -np.pi) + 0.3,
                            np.minimum(robot.upper, np.pi) - 0.3, (200, 1, robot.dof))
        scale = np.exp(rng.uniform(np.log(1e-3), np.log(0.3), (200, 1, 1)))  # [rad] a step
        q = start + np.cumsum(scale * rng.normal(0, 1, (200, n, robot.dof)), axis=1)
        want_q, want_code, want_cost = _numpy_judge(q, dt, robot.lower, robot.upper,
                                                    robot.velocity_limits)
        got = path_limits.judge_paths(q, dt, robot.lower, robot.upper, robot.velocity_limits)
        assert set(want_code.tolist()) >= {path_limits.WITHIN, path_limits.TOO_FAST}
        np.testing.assert_array_equal(got["code"], want_code)
        np.testing.assert_allclose(got["cost"], want_cost, rtol=1e-12)
        within = want_code != path_limits.OUT_OF_LIMITS
        np.testing.assert_allclose(got["q"][within], want_q[within], atol=1e-12)
        fast = got["code"] == path_limits.TOO_FAST
        for s in np.flatnonzero(fast)[:10]:  # the first offending step and joint
            i, j = got["index"][s], got["joint"][s]
            step = np.abs(np.diff(got["q"][s], axis=0)) / dt[:, None]
            over = np.argwhere(step > robot.velocity_limits)
            assert (i, j) == tuple(over[0]) and np.isclose(got["speed"][s], step[i, j])
