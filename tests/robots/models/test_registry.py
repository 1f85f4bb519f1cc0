from __future__ import annotations

import numpy as np
import pytest

from forkful.robots import ForkfulError, UnknownRobotError, load_robot, robot_names

ALL = ["kinova_mico", "niryo_one", "niryo_one_v2", "pepper_left_arm", "ur5"]


def test_registry_lists_the_five_robots() -> None:
    assert robot_names() == ALL


def test_unknown_robot_names_the_choices() -> None:
    with pytest.raises(UnknownRobotError) as info:
        load_robot("jaco2")
    message = str(info.value)
    assert "jaco2" in message
    for name in ALL:
        assert name in message
    assert isinstance(info.value, ForkfulError)


@pytest.mark.parametrize("name", ALL)
def test_model_exposes_limits_and_kinematics(name: str) -> None:
    robot = load_robot(name)
    assert robot.name == name
    assert robot.urdf_path.is_file()
    dof = 5 if name == "pepper_left_arm" else 6
    assert robot.dof == dof and len(robot.joint_names) == dof
    for arr in (robot.lower, robot.upper, robot.velocity_limits, robot.acceleration_limits):
        assert arr.shape == (dof,)
    assert np.all(robot.lower < robot.upper)
    assert np.all(robot.velocity_limits > 0) and np.all(robot.acceleration_limits > 0)
    assert robot.within_limits(robot.home)
    T = robot.fk(robot.home)
    assert T.shape == (4, 4)
    np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(T[3], [0, 0, 0, 1])
    assert robot.jacobian(robot.home).shape == (6, dof)


def test_wrong_joint_count_is_a_clear_error() -> None:
    robot = load_robot("ur5")
    with pytest.raises(ForkfulError, match="6 joint values"):
        robot.fk(np.zeros(5))


def test_clip_and_limits() -> None:
    robot = load_robot("niryo_one")
    q = robot.upper + 1.0
    assert not robot.within_limits(q)
    np.testing.assert_array_equal(robot.clip(q), robot.upper)


def test_niryo_one_v1_limits_follow_the_thesis_arm() -> None:
    v1, v2 = load_robot("niryo_one"), load_robot("niryo_one_v2")
    np.testing.assert_allclose(v1.upper[1:3], [0.628319, 0.994838])
    np.testing.assert_allclose(v2.upper[1:3], [0.640187, np.pi / 2])
    assert v1.tool_frame == "spoon_link" and v2.tool_frame == "tool_link"
    # At q = 0 the spoon tip differs from the hand by the spoon offset (0.125, 0, 0.031).
    hand = v1.frame_pose(np.zeros(6), "hand_link")
    spoon = v1.fk(np.zeros(6))
    np.testing.assert_allclose(np.linalg.inv(hand) @ spoon[:, 3], [0.125, 0, 0.031, 1],
                               atol=1e-12)


def test_mico_matches_the_vendor_dh_lengths() -> None:
    """D1 = 0.2755 (base to shoulder), D2 = 0.29 (upper arm), D6 = 0.16 (hand), any q."""
    mico = load_robot("kinova_mico")
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = mico.random_configuration(rng)
        p2 = mico.frame_pose(q, "link_2")[:3, 3]
        p3 = mico.frame_pose(q, "link_3")[:3, 3]
        p6 = mico.frame_pose(q, "link_6")[:3, 3]
        tool = mico.fk(q)[:3, 3]
        assert p2[2] == pytest.approx(0.2755, abs=1e-12)
        assert np.linalg.norm(p3 - p2) == pytest.approx(0.29, abs=1e-12)
        assert np.linalg.norm(tool - p6) == pytest.approx(0.16, abs=1e-12)


def test_pepper_arm_is_qibullets() -> None:
    pepper = load_robot("pepper_left_arm")
    assert pepper.joint_names == ["LShoulderPitch", "LShoulderRoll", "LElbowYaw",
                                  "LElbowRoll", "LWristYaw"]
    np.testing.assert_allclose(pepper.lower, [-2.08567, 0.00872665, -2.08567, -1.56207,
                                              -1.82387])
    np.testing.assert_allclose(pepper.velocity_limits, [7.33998, 9.22756, 7.33998, 9.22756,
                                                        17.3835])


def _rotation_log(R: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(R).as_rotvec()


@pytest.mark.parametrize("name", ALL)
def test_jacobian_matches_finite_differences(name: str) -> None:
    robot = load_robot(name)
    rng = np.random.default_rng(11)
    q = robot.random_configuration(rng)
    J = robot.jacobian(q)
    T0 = robot.fk(q)
    eps = 1e-7
    for i in range(robot.dof):
        dq = np.zeros(robot.dof)
        dq[i] = eps
        T1 = robot.fk(q + dq)
        np.testing.assert_allclose((T1[:3, 3] - T0[:3, 3]) / eps, J[:3, i], atol=1e-5)
        omega = _rotation_log(T1[:3, :3] @ T0[:3, :3].T) / eps  # world-aligned angular rate
        np.testing.assert_allclose(omega, J[3:, i], atol=1e-5)
