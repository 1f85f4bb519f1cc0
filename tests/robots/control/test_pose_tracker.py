"""The Jacobian pose tracker (thesis §3.1.3, appendix A.6) on the real robot models."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from forkful.robots.control.pose_tracker import PoseTracker, TrackerConfig
from forkful.robots.models.registry import load_robot


def _moved(T: np.ndarray, dp: tuple[float, float, float], axis=(0.0, 0.0, 1.0),
           angle: float = 0.0) -> np.ndarray:
    out = T.copy()
    out[:3, 3] += dp
    out[:3, :3] = pin.exp3(np.asarray(axis) * angle) @ T[:3, :3]
    return out


@pytest.mark.parametrize("name", ["ur5", "niryo_one"])
def test_steps_are_bounded_and_reach_the_target(name: str) -> None:
    model = load_robot(name)
    config = TrackerConfig(translation_step=0.004, rotation_step=0.02)
    tracker = PoseTracker(model, config)
    q = model.home.copy()
    target = _moved(model.fk(q), (0.04, -0.05, 0.03), axis=(0, 0, 1), angle=0.3)
    for _ in range(3000):
        before = model.fk(q)
        step = tracker.step(q, target)
        after = model.fk(step.q)
        assert np.linalg.norm(after[:3, 3] - before[:3, 3]) <= 1.05 * config.translation_step
        turn = np.linalg.norm(pin.log3(after[:3, :3] @ before[:3, :3].T))
        assert turn <= 1.05 * config.rotation_step + 1e-3
        assert model.within_limits(step.q)
        q = step.q
        if step.status != "moving":
            break
    assert step.status == "reached", step.reason
    assert np.linalg.norm(model.fk(q)[:3, 3] - target[:3, 3]) < config.position_tolerance


def test_a_target_past_a_joint_limit_is_reported_stuck_and_it_holds_still() -> None:
    model = load_robot("niryo_one")
    tracker = PoseTracker(model)
    q = model.home.copy()
    T = model.fk(q)
    far = _moved(T, (0.0, 0.0, 1.5))  # far above the arm's reach
    q, step = tracker.track(q, far, max_cycles=5000)
    assert step.status == "stuck" and step.reason.startswith("stuck")
    assert "cm" in step.reason
    again = tracker.step(q, far)
    assert again.status == "stuck"
    np.testing.assert_array_equal(again.q, q)  # it does not spin
    q, step = tracker.track(q, T, max_cycles=5000)  # a new target: it moves again
    assert step.status == "reached"


def test_joint_limits_hold_and_the_blocking_joint_is_named() -> None:
    model = load_robot("ur5")
    q0 = model.home.copy()
    upper = model.upper.copy()
    model.upper = q0 + 0.05  # narrow every joint's range around home
    try:
        tracker = PoseTracker(model, TrackerConfig(stall_cycles=40))
        q, step = tracker.track(q0, _moved(model.fk(q0), (0.2, 0.2, -0.1)), max_cycles=4000)
        assert np.all(q <= model.upper + 1e-12) and np.all(q >= model.lower - 1e-12)
        assert step.status == "stuck" and "limit" in step.reason
        assert any(n in step.reason for n in model.joint_names)
    finally:
        model.upper = upper


def test_a_moving_mouth_is_tracked_without_replanning() -> None:
    model = load_robot("ur5")
    tracker = PoseTracker(model, TrackerConfig(translation_step=0.003))
    q = model.home.copy()
    T0 = model.fk(q)
    errors = []
    for k in range(1500):  # a mouth swaying 4 cm at 0.2 Hz, sampled at 500 Hz
        t = k / 500.0
        target = _moved(T0, (0.0, 0.04 * np.sin(2 * np.pi * 0.2 * t), 0.0))
        step = tracker.step(q, target)
        q = step.q
        errors.append(step.position_error)
    assert max(errors[300:]) < 0.005  # at most 5 mm behind a 2.5 cm/s mouth


def test_cylindrical_planning_keeps_away_from_the_base() -> None:
    model = load_robot("ur5")
    q = model.home.copy()
    T = model.fk(q)
    start_r = float(np.hypot(*T[:2, 3]))
    # Swing to the mirror image of the start: a Cartesian line would pass the base.
    target = T.copy()
    target[:2, 3] = -T[:2, 3]
    target[:3, :3] = pin.exp3(np.array([0, 0, np.pi])) @ T[:3, :3]
    radii = {}
    for cylindrical in (False, True):
        tracker = PoseTracker(model, TrackerConfig(cylindrical=cylindrical,
                                                   rotation_step=0.05))
        qq, rs = q.copy(), []
        for _ in range(4000):
            step = tracker.step(qq, target)
            qq = step.q
            rs.append(float(np.hypot(*model.fk(qq)[:2, 3])))
            if step.status != "moving":
                break
        radii[cylindrical] = (min(rs), step.status)
    assert radii[True][1] == "reached"
    assert radii[True][0] > 0.9 * start_r  # the arc stays out at the start radius
    assert radii[False][0] < 0.5 * radii[True][0]  # the straight line cuts past the base
