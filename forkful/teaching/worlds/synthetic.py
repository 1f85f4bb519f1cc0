"""Generated kinesthetic-style demonstrations, for samples, tests and benchmarks.

A person moving a multi-joint arm by hand can only drive a few joints at a time, and
friction holds the others still (thesis Fig. 4.6): joint curves are flat, then move,
then flat again, with a little hand tremor and encoder quantisation on top. That is
the roughness PSPS removes. :func:`kinesthetic_demo` reproduces that character
deterministically from a seed.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from forkful.errors import TrajectoryError
from forkful.robots.models.registry import load_robot
from forkful.robots.transforms import xyzw_to_wxyz
from forkful.teaching.pose_trajectory import PoseTrajectory
from forkful.teaching.trajectory import MIN_SAMPLES, Source, Trajectory

#: Encoder resolution of the generated recordings [rad] (about 0.02 degrees).
ENCODER_STEP = 3e-4


def _smoothstep(s: np.ndarray) -> np.ndarray:
    s = np.clip(s, 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


def kinesthetic_demo(n: int = 600, dof: int = 5, rate_hz: float = 20.0, seed: int = 0,
                     robot: str | None = None, joints_at_once: int = 2,
                     amplitude: float = 0.5, tremor: float = 0.004,
                     name: str = "generated kinesthetic demonstration") -> Trajectory:
    """A joint-space demonstration where joints move a few at a time.

    ``n`` samples at ``rate_hz`` [Hz] (at least 4); with ``robot`` given, ``dof`` and the names come
    from the model, the motion starts at its home pose and stays inside its limits
    [rad]. ``amplitude`` is the typical size of one hand move [rad]; ``tremor`` the
    standard deviation of the hand's jitter while a joint is being moved [rad].
    """
    if n < MIN_SAMPLES:
        raise TrajectoryError(f"a demonstration needs at least {MIN_SAMPLES} samples")
    rng = np.random.default_rng(seed)
    names: tuple[str, ...] = ()
    if robot is not None:
        model = load_robot(robot)
        dof, names = model.dof, tuple(model.joint_names)
        start, lower, upper = model.home.copy(), model.lower, model.upper
    else:
        start, lower, upper = np.zeros(dof), np.full(dof, -np.pi), np.full(dof, np.pi)
    t = np.arange(n) / rate_hz
    q = np.tile(start, (n, 1))
    # Hand moves one after another: each lasts 0.8-2.5 s and drives `joints_at_once`
    # joints while friction holds the rest; short pauses (0.2-1.2 s) between them.
    current = start.copy()
    i = int(rng.integers(1, max(2, n // 20)))
    while i < n - 2:
        length = int(rng.uniform(0.8, 2.5) * rate_hz) + 2
        if i + length >= n - 1:  # the hand stops before the recording does
            break
        i0, i1 = i, i + length
        moving = rng.choice(dof, size=min(joints_at_once, dof), replace=False)
        target = current.copy()
        span = upper[moving] - lower[moving]
        step = rng.normal(0.0, amplitude, size=moving.size)
        target[moving] = np.clip(current[moving] + step, lower[moving] + 0.05 * span,
                                 upper[moving] - 0.05 * span)
        s = _smoothstep((np.arange(n - i0)) / max(i1 - i0, 1))[:, None]
        q[i0:] = current + (target - current) * s
        active = np.arange(i0, i1 + 1)
        q[np.ix_(active, moving)] += rng.normal(0.0, tremor, (active.size, moving.size))
        current = target
        i = i1 + int(rng.uniform(0.2, 1.2) * rate_hz) + 1
    q = np.round(q / ENCODER_STEP) * ENCODER_STEP
    q = np.clip(q, lower, upper)
    return Trajectory(times=t, positions=q, names=names, robot=robot, source=Source.GENERATED,
                      space="joint", name=name)


def fork_pickup(n: int = 100, rate_hz: float = 10.0, depth: float = 0.10,
                lift: float = 0.12, final_pitch: float = 0.35,
                name: str = "generated fork pickup") -> PoseTrajectory:
    """A caprese pickup as in thesis Fig. 5.1, as fork-tip poses (x along the prongs).

    The fork comes down from ``depth`` [m] above the slice with its prongs vertical,
    pierces it, tilts towards world -x until the prongs are ``final_pitch`` [rad] below
    level (the real recording ends about 0.35 rad below level), then lifts ``lift``
    [m] holding that tilt. The pick point (lowest tip) is the origin.
    """
    if n < 3 * MIN_SAMPLES:
        raise TrajectoryError(f"a pickup needs at least {3 * MIN_SAMPLES} samples")
    t = np.arange(n) / rate_hz
    a, b = n // 3, 2 * n // 3
    s = np.linspace(0.0, 1.0, n)
    pos = np.zeros((n, 3))
    pos[:a, 2] = depth * (1.0 - _smoothstep(s[:a] / s[a - 1]))
    pos[b:, 2] = lift * _smoothstep((s[b:] - s[b]) / (1.0 - s[b]))
    pos[b:, 0] = -0.03 * _smoothstep((s[b:] - s[b]) / (1.0 - s[b]))  # drawn back a little
    # Tilt from prongs down (x = -z_world) to prongs level along -x_world, about world y.
    tilt = np.zeros(n)
    tilt[a:b] = _smoothstep((s[a:b] - s[a]) / (s[b - 1] - s[a]))
    tilt[b:] = 1.0
    # rotation about world y applied to "prongs along -x": -pi/2 is straight down
    angle = -np.pi / 2 + (np.pi / 2 - final_pitch) * tilt
    rot = Rotation.from_euler("y", angle[:, None]) * Rotation.from_euler("z", np.pi)
    quats = rot.as_quat()
    return PoseTrajectory(times=t, positions=pos, quaternions=xyzw_to_wxyz(quats),
                          frame="fork_tip", source=Source.GENERATED, name=name)


#: Pepper serving rice (thesis §4.3.3), as hand-guided joint poses [rad] of its left arm
#: (LShoulderPitch, LShoulderRoll, LElbowYaw, LElbowRoll, LWristYaw): from home, over
#: the rice container, down into the rice, dragged through it, lifted, over the target
#: bowl, tipped out and back; the spoon's tip (:mod:`forkful.robots.models.utensils`)
#: goes where the poses say. ``True`` marks the drag, where every joint moves at once
#: (the hand pulls the spoon through the rice); elsewhere joints move a few at a time.
PEPPER_SERVING: tuple[tuple[tuple[float, ...], bool], ...] = (
    ((1.20, 0.30, -1.20, -0.60, 0.00), False),
    ((1.50, 0.84, -1.39, -1.37, -0.06), False),
    ((1.34, 0.50, -1.24, -0.66, -0.09), False),
    ((1.21, 0.65, -1.24, -0.36, -0.09), True),
    ((1.35, 0.86, -1.29, -0.92, -0.07), False),
    ((1.18, 1.10, -1.24, -0.36, -0.13), False),
    ((1.18, 1.10, -1.24, -0.36, 0.87), False),
    ((1.18, 1.10, -1.24, -0.36, -0.13), False),
)


def kinesthetic_serving(rate_hz: float = 20.0, seed: int = 3, joints_at_once: int = 2,
                        tremor: float = 0.0002, keyframes=PEPPER_SERVING,
                        robot: str = "pepper_left_arm",
                        name: str = "generated kinesthetic serving") -> Trajectory:
    """A serving motion through ``keyframes`` (joint poses [rad], drag flags), taught the
    way a hand guides an arm: between two poses the joints that change move
    ``joints_at_once`` at a time, one group after another (1-1.6 s each, longer for
    a long move, so no joint passes a third of its acceleration limit), with a pause
    between poses; in a drag they all move together. Hand ``tremor`` [rad] and encoder
    quantisation on top. Deterministic from ``seed``."""
    rng = np.random.default_rng(seed)
    model = load_robot(robot)
    poses = [np.array(q, dtype=float) for q, _ in keyframes]
    pieces: list[np.ndarray] = [np.tile(poses[0], (int(0.5 * rate_hz), 1))]
    for (q_to, drag), q_from in zip(keyframes[1:], poses[:-1], strict=True):
        q_to = np.array(q_to, dtype=float)
        moving = np.flatnonzero(np.abs(q_to - q_from) > 1e-9)[::-1]  # hand end first
        groups = ([moving] if drag else
                  [moving[i: i + joints_at_once] for i in range(0, len(moving), joints_at_once)])
        current = q_from.copy()
        for group in groups:
            # a smoothstep over T s peaks at 6 Δ / T² [rad/s²]
            slowest = float(np.max(np.sqrt(6 * np.abs(q_to[group] - current[group])
                                           / (0.35 * model.acceleration_limits[group]))))
            seconds = max(rng.uniform(1.4 if drag else 1.0, 2.0 if drag else 1.6), slowest)
            steps = int(seconds * rate_hz) + 2
            s = _smoothstep(np.arange(1, steps + 1) / steps)[:, None]
            seg = np.tile(current, (steps, 1))
            seg[:, group] = current[group] + (q_to[group] - current[group]) * s
            seg[:, group] += rng.normal(0.0, tremor, (steps, group.size))
            pieces.append(seg)
            current = seg[-1].copy()
            current[group] = q_to[group]
        pause = int(rng.uniform(0.2, 0.6) * rate_hz) + 1
        pieces.append(np.tile(current, (pause, 1)))
    q = np.concatenate(pieces)
    q = np.clip(np.round(q / ENCODER_STEP) * ENCODER_STEP, model.lower, model.upper)
    t = np.arange(len(q)) / rate_hz
    return Trajectory(times=t, positions=q, names=tuple(model.joint_names), robot=robot,
                      source=Source.GENERATED, space="joint", name=name)
