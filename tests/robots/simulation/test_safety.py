from __future__ import annotations

import numpy as np
import pytest

from forkful.robots import ForkfulError, load_robot
from forkful.robots.simulation.layouts import LAYOUTS, layout_for
from forkful.robots.simulation.safety import SafetyChecker, SafetyConfig
from forkful.server.bootstrap import sample_demonstration
from forkful.teaching.psps import PSPS


@pytest.fixture(scope="module")
def niryo() -> SafetyChecker:
    return SafetyChecker("niryo_one")


def _hold(q: np.ndarray, n: int = 50, rate: float = 20.0) -> tuple[np.ndarray, np.ndarray]:
    return np.arange(n) / rate, np.tile(q, (n, 1))


def test_a_still_arm_at_home_is_safe(niryo: SafetyChecker) -> None:
    report = niryo.check(*_hold(niryo.model.home))
    assert report.ok and report.reason == "" and report.samples == 50


def test_limits_speed_and_acceleration_are_named(niryo: SafetyChecker) -> None:
    t, q = _hold(niryo.model.home)
    q = q.copy()
    q[30:, 2] = niryo.model.upper[2] + 0.1
    report = niryo.check(t, q)
    kinds = {v.kind for v in report.violations}
    assert {"joint_limit", "velocity", "acceleration"} <= kinds
    limit = next(v for v in report.violations if v.kind == "joint_limit")
    assert limit.joint == "joint_3" and limit.t == pytest.approx(1.5)
    assert limit.message.startswith("joint_3 leaves its range")
    speed = next(v for v in report.violations if v.kind == "velocity")
    assert speed.message.startswith("joint_3 exceeds 2.0 rad/s at t = 1.4 s")


def test_velocity_scale_tightens_the_check(niryo: SafetyChecker) -> None:
    t = np.arange(100) / 20.0
    q = np.tile(niryo.model.home, (100, 1))
    q[:, 0] = 1.2 * np.sin(t)  # peaks at 1.2 rad/s; joint_1's limit is 2.2 rad/s
    assert not any(v.kind == "velocity" for v in niryo.check(t, q).violations)
    strict = SafetyChecker("niryo_one", SafetyConfig(velocity_scale=0.4, collisions=False))
    assert any(v.kind == "velocity" for v in strict.check(t, q).violations)


def test_collisions_with_the_table_and_itself() -> None:
    checker = SafetyChecker("ur5", SafetyConfig(acceleration_scale=100, velocity_scale=100))
    down = checker.model.home.copy()
    down[1] = 0.3  # the forearm goes down into the table
    report = checker.check(*_hold(down, n=5))
    hit = next(v for v in report.violations if v.kind == "scene_collision")
    assert "hits the table" in hit.message
    folded = np.array([0.0, -1.57, 2.9, 0.0, 0.0, 0.0])
    report = checker.check(*_hold(folded, n=5))
    assert any(v.kind == "self_collision" for v in report.violations)


def test_seeded_demo_proposals_are_safe_in_peppers_scene() -> None:
    demo = sample_demonstration()
    checker = SafetyChecker("pepper_left_arm")
    run = PSPS(demo, 0.1)
    for _ in range(3):
        p = run.current()
        assert checker.check(p.trajectory.times, p.trajectory.positions).ok
        run.label(True)


def test_every_robot_has_a_scene() -> None:
    for name in ("ur5", "niryo_one", "niryo_one_v2", "kinova_mico", "pepper_left_arm"):
        assert name in LAYOUTS
        checker = SafetyChecker(name)
        assert checker.check(*_hold(load_robot(name).home, n=3)).ok, name
        checker.close()
    with pytest.raises(ForkfulError, match="scenes exist for"):
        layout_for("r2d2")
