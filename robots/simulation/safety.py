"""Check a joint trajectory in simulation before anyone is asked to watch it.

A proposal passes when, at every sample, it stays within the joint limits and within
the velocity and acceleration limits (each robot's own, times a configurable scale),
and when the arm touches neither itself nor the table and objects of its scene. The
collisions are checked in PyBullet at the trajectory's sample rate. Every violation
comes with a sentence a caretaker can read: "joint_3 exceeds 2.0 rad/s at t = 3.4 s".

Self-collision skips adjacent links, and also pairs that already touch in the home
pose. Those are primitive links meeting at a joint, not a collision
(:meth:`PyBulletWorld.add_robot`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import pybullet as pb

from forkful.robots.models.registry import load_robot
from forkful.robots.simulation.pybullet_world import PyBulletWorld
from forkful.robots.simulation.scene import add_scene, layout_for


@dataclass(frozen=True)
class SafetyConfig:
    velocity_scale: float = 1.0  # fraction of each joint's velocity limit allowed
    acceleration_scale: float = 1.0  # fraction of each joint's acceleration limit allowed
    collisions: bool = True


@dataclass(frozen=True)
class Violation:
    """One broken rule: its kind, when [s], which joint or bodies, and the sentence."""

    kind: str  # joint_limit | velocity | acceleration | self_collision | scene_collision
    t: float
    message: str
    joint: str | None = None


@dataclass
class SafetyReport:
    """The first violation of each kind (empty when safe), samples checked, seconds taken."""

    violations: list[Violation] = field(default_factory=list)
    samples: int = 0
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return not self.violations

    @property
    def reason(self) -> str:
        """The earliest violation's sentence ("" when safe)."""
        return min(self.violations, key=lambda v: v.t).message if self.violations else ""


class SafetyChecker:
    """Checks trajectories of one robot model in its scene (one PyBullet client)."""

    def __init__(self, model: str, config: SafetyConfig | None = None) -> None:
        self.config = config or SafetyConfig()
        self.model = load_robot(model)
        self.world = PyBulletWorld(gravity=0.0)
        self.arm = self.world.add_robot(self.model, self_collision=True)
        self.bodies = add_scene(self.world, layout_for(model))
        self.names = {v: k for k, v in self.bodies.items()}
        cid = self.world.client
        self.link_names = {-1: "base"} | {i: name for name, i in self.arm.link_index.items()}
        self.arm.reset(self.model.home)
        pb.performCollisionDetection(physicsClientId=cid)
        # The base stands on the table (and the links bolted to it may touch it).
        for c in pb.getContactPoints(self.arm.body, self.bodies["table"], physicsClientId=cid):
            pb.setCollisionFilterPair(self.arm.body, self.bodies["table"], c[3], -1, 0,
                                      physicsClientId=cid)

    def close(self) -> None:
        self.world.close()

    def _collision(self) -> str | None:
        cid = self.world.client
        pb.performCollisionDetection(physicsClientId=cid)
        for c in pb.getContactPoints(bodyA=self.arm.body, physicsClientId=cid):
            if c[8] >= 0.0:  # near misses inside the contact margin are not contacts
                continue
            a = self.link_names.get(c[3], str(c[3]))
            if c[2] == self.arm.body:
                return f"self:{a}/{self.link_names.get(c[4], str(c[4]))}"
            return f"scene:{a}/{self.names.get(c[2], 'object')}"
        return None

    def check(self, times: np.ndarray, positions: np.ndarray) -> SafetyReport:
        """Check positions (n, dof) [rad] at times [s]; collisions at every sample."""
        start = time.perf_counter()
        t = np.asarray(times, dtype=float)
        q = np.asarray(positions, dtype=float)
        t_rel = t - t[0]
        names, m = self.model.joint_names, self.model
        out: dict[str, Violation] = {}

        def first(kind: str, mask: np.ndarray, message) -> None:
            hits = np.argwhere(mask)
            if hits.size and kind not in out:
                i, j = (int(v) for v in hits[0])
                out[kind] = Violation(kind, float(t_rel[i]), message(i, j), names[j])

        first("joint_limit", (q < m.lower) | (q > m.upper), lambda i, j: (
            f"{names[j]} leaves its range [{m.lower[j]:.2f}, {m.upper[j]:.2f}] rad at "
            f"t = {t_rel[i]:.1f} s ({q[i, j]:.2f} rad)"))
        dt = np.diff(t)
        v = np.diff(q, axis=0) / dt[:, None]
        v_max = m.velocity_limits * self.config.velocity_scale
        first("velocity", np.vstack([np.abs(v) > v_max, np.zeros((1, m.dof), bool)]),
              lambda i, j: f"{names[j]} exceeds {v_max[j]:.1f} rad/s at t = {t_rel[i]:.1f} s "
                           f"({abs(v[i, j]):.2f} rad/s)")
        if len(t) > 2:
            a = np.diff(v, axis=0) / ((dt[1:] + dt[:-1]) / 2)[:, None]
            a_max = m.acceleration_limits * self.config.acceleration_scale
            first("acceleration", np.vstack([np.zeros((1, m.dof), bool), np.abs(a) > a_max,
                                             np.zeros((1, m.dof), bool)]),
                  lambda i, j: f"{names[j]} exceeds {a_max[j]:.1f} rad/s² at "
                               f"t = {t_rel[i]:.1f} s ({abs(a[i - 1, j]):.2f} rad/s²)")
        if self.config.collisions:
            for i, qi in enumerate(q):
                self.arm.reset(qi)
                hit = self._collision()
                if hit is None:
                    continue
                kind, what = hit.split(":", 1)
                a_name, b_name = what.split("/")
                if kind == "self":
                    message = f"{a_name} hits {b_name} at t = {t_rel[i]:.1f} s"
                    out["self_collision"] = Violation("self_collision", float(t_rel[i]),
                                                      message)
                else:
                    message = f"{a_name} hits the {b_name} at t = {t_rel[i]:.1f} s"
                    out["scene_collision"] = Violation("scene_collision", float(t_rel[i]),
                                                       message)
                break  # the first contact is reason enough
        report = SafetyReport(sorted(out.values(), key=lambda x: x.t), len(t),
                              time.perf_counter() - start)
        return report
