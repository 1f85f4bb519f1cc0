"""Cross-robot transfer on the UR5 (closed form) and the Niryo One (DLS)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from forkful.errors import ForkfulError
from forkful.robots import load_robot
from forkful.robots.models.utensils import fork_on_flange
from forkful.teaching.formats.trajectory_io import load_trajectory
from forkful.teaching.pose_trajectory import PoseTrajectory
from forkful.teaching.trajectory import Source
from forkful.teaching.worlds.synthetic import fork_pickup
from forkful.transfer.retarget import (
    Transfer,
    TransferConfig,
    pick_index,
    place,
)


@pytest.fixture(scope="module")
def ur5() -> Transfer:
    return Transfer("ur5")


def test_place_puts_the_pick_point_on_the_food_and_turns_about_it() -> None:
    T = fork_pickup().matrices()
    food = np.array([0.4, -0.2, 0.025])
    placed = place(T, food, np.array([0.0, np.pi / 2]))
    k = pick_index(T)
    np.testing.assert_allclose(placed[:, k, :3, 3], [food, food], atol=1e-12)
    radius = np.linalg.norm(placed[:, :, :2, 3] - food[:2], axis=2)
    np.testing.assert_allclose(radius[0], radius[1], atol=1e-12)  # a rotation about the food
    np.testing.assert_allclose(placed[0, :, 2, 3] - food[2], T[:, 2, 3] - T[k, 2, 3])
    np.testing.assert_allclose(placed[1, :, :3, 0] @ [0, 1, 0], placed[0, :, :3, 0] @ [1, 0, 0],
                               atol=1e-12)  # headings turned by 90 degrees


def test_ur5_replay_reproduces_the_tool_path(ur5: Transfer) -> None:
    poses = fork_pickup()
    result = ur5.transfer(poses, np.array([0.4, 0.0]))
    best = result.best
    assert best is not None and result.trajectory is not None
    traj = result.trajectory
    assert traj.robot == "ur5" and traj.source is Source.RETARGETED and traj.n == poses.n
    robot = load_robot("ur5")
    want = place(poses.matrices(), result.food, np.array([best.angle]))[0]
    got = np.array([robot.fk(q) @ fork_on_flange() for q in traj.positions])
    np.testing.assert_allclose(got, want, atol=1e-8)
    assert all(robot.within_limits(q) for q in traj.positions)
    speed = np.abs(np.diff(traj.positions, axis=0)) / np.diff(traj.times)[:, None]
    assert np.all(speed <= robot.velocity_limits)
    assert best.cost == pytest.approx(np.sum(np.linalg.norm(np.diff(traj.positions, axis=0),
                                                            axis=1)))
    assert all(c.cost >= best.cost for c in result.candidates if c.feasible)
    assert result.summary()["feasible"] and result.reason_counts()["feasible"] >= 1


def test_behind_the_base_self_collides_unless_rotated(ur5: Transfer) -> None:
    """Thesis Fig. 5.4: the recorded heading puts the UR5's wrist into its own arm."""
    poses = fork_pickup()
    recorded = ur5.transfer(poses, np.array([-0.35, 0.0]), rotate=False)
    assert recorded.best is None
    assert "self_collision" in recorded.reason_counts()
    turned = ur5.transfer(poses, np.array([-0.35, 0.0]))
    assert turned.best is not None and turned.best.angle != 0.0


def test_checks_reject_jumps_speed_and_reach() -> None:
    poses = fork_pickup()
    jumpy = Transfer("ur5", TransferConfig(max_joint_step=1e-4, check_collisions=False))
    assert set(jumpy.transfer(poses, [0.4, 0.0]).reason_counts()) <= {"joint_jump",
                                                                       "unreachable"}
    fast = Transfer("ur5", TransferConfig(duration_scale=0.005, check_collisions=False))
    assert "velocity" in fast.transfer(poses, [0.4, 0.0]).reason_counts()
    far = Transfer("ur5", TransferConfig(rotations=4)).transfer(poses, [2.0, 0.0])
    assert far.best is None and far.reason_counts() == {"unreachable": 4}
    with pytest.raises(ForkfulError, match="rotations"):
        Transfer("ur5", TransferConfig(rotations=0))


def test_dls_transfer_onto_the_niryo_one() -> None:
    robot = load_robot("niryo_one")
    q = np.column_stack([np.linspace(0.0, 0.3, 40), np.full(40, -0.6), np.linspace(-0.6, -0.4, 40),
                         np.full(40, 0.1), np.linspace(1.3, 1.4, 40), np.zeros(40)])
    T = np.array([robot.fk(qi) for qi in q])
    from forkful.teaching.pose_trajectory import PoseTrajectory

    poses = PoseTrajectory.from_matrices(np.arange(40) * 0.1, T)
    transfer = Transfer("niryo_one", TransferConfig(rotations=4, check_collisions=False))
    pick = T[pick_index(T), :2, 3]
    result = transfer.transfer(poses, pick, rotate=False)
    assert result.best is not None
    want = place(T, transfer.food_point(pick), np.array([0.0]))[0]
    got = np.array([robot.fk(qi) for qi in result.trajectory.positions])
    np.testing.assert_allclose(got[:, :3, 3], want[:, :3, 3], atol=1e-4)


def test_real_niryo_fork_recording_on_the_ur5(shared_data: Path, ur5: Transfer) -> None:
    poses = load_trajectory(shared_data / "demonstrations/niryo_one/acquire_tomato.txt",
                            kind="pose", arm=1)
    result = ur5.transfer(poses, np.array([0.4, 0.1]))
    assert result.best is not None and result.trajectory.n == 95


def test_transferred_trajectory_enters_a_psps_session(ur5: Transfer, tmp_path: Path) -> None:
    from forkful.teaching.formats.trajectory_io import save_trajectory
    from forkful.teaching.psps import PSPS

    result = ur5.transfer(fork_pickup(), np.array([0.45, 0.2]))
    path = save_trajectory(result.trajectory, tmp_path / "ur5.json")
    stored = load_trajectory(path)  # what POST /api/demonstrations (format json) reads
    assert stored.robot == "ur5" and stored.source is Source.RETARGETED
    proposal = PSPS(stored, delta0=0.01).current()
    assert proposal.distance == pytest.approx(0.01, rel=1e-6)


IDENTITY = [("niryo_one/scoop_yogurt.txt", "niryo_one", "joint", None),
            ("niryo_one/deposit_yogurt.txt", "niryo_one", "joint", None),
            ("niryo_one/wash_spoon.txt", "niryo_one", "joint", None),
            ("niryo_one/scoop_yogurt_poses.txt", "niryo_one", "pose", None),
            ("niryo_one/deposit_yogurt_poses.txt", "niryo_one", "pose", None),
            ("niryo_one/wash_spoon_poses.txt", "niryo_one", "pose", None),
            ("niryo_one/draw_circle.txt", "niryo_one", "pose", None),
            ("niryo_one/short_fork_stab.txt", "niryo_one", "pose", None),
            ("niryo_one/acquire_tomato.txt", "niryo_one", "pose", 0),
            ("niryo_one/acquire_tomato.txt", "niryo_one", "pose", 1),
            ("niryo_one/deposit_tomato.txt", "niryo_one", "pose", 0),
            ("niryo_one/deposit_tomato.txt", "niryo_one", "pose", 1),
            ("ur5/ur5_translated_pose_data.txt", "ur5", "pose", None)]


@pytest.mark.parametrize(("file", "robot", "kind", "arm"), IDENTITY)
def test_identity_transfer_of_every_real_recording_is_feasible(shared_data: Path, file: str,
                                                               robot: str, kind: str,
                                                               arm: int | None) -> None:
    """Replayed on its own arm where and as it was recorded, a real motion is feasible:
    the arm did it (kinematics, joint and speed limits, self-collision)."""
    path = shared_data / "demonstrations" / file
    if kind == "joint":
        joints = load_trajectory(path, robot=robot)
        model = load_robot(robot)
        poses = PoseTrajectory.from_matrices(joints.times, [model.fk(q) for q in
                                                            joints.positions],
                                             frame=model.tool_frame, robot=robot)
    else:
        poses = load_trajectory(path, kind="pose", arm=arm)
    result = Transfer(robot).identity(poses)
    assert result.best is not None, result.reason_counts()
    replayed = result.trajectory
    assert replayed is not None and replayed.meta["time_origin"] == pytest.approx(
        float(poses.times[0]))
    # The replay follows the recorded tool path.
    model = load_robot(robot)
    T = poses.matrices()
    tip = np.array([model.fk(q)[:3, 3] for q in replayed.positions])
    if robot == "ur5":
        tip = np.array([(model.fk(q) @ fork_on_flange())[:3, 3] for q in replayed.positions])
    assert np.max(np.linalg.norm(tip - T[:, :3, 3], axis=1)) < 2e-3
    if kind == "joint":
        np.testing.assert_allclose(replayed.positions, joints.positions, atol=1e-3)
