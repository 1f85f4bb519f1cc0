"""Check a joint trajectory in simulation before anyone is asked to watch it.

A proposal passes when, at every sample, it stays within the joint limits and within
the velocity and acceleration limits (each robot's own, times a configurable scale),
and when the arm touches neither itself nor the table and objects of its scene. The
collisions are checked in PyBullet at the trajectory's sample rate. Every violation
comes with a sentence a caretaker can read: "joint_3 exceeds 2.0 rad/s at t = 3.4 s".

Self-collision skips adjacent links, and also pairs that already touch in the home
pose. Those are primitive links meeting at a joint, not a collision
(:meth:`PyBulletWorld.add_robot`).

The arm holds the task's utensil (a spoon by default): where its model ends at the
flange, the utensil's box (:func:`forkful.robots.models.utensils.tool_box`, the same
box the transfer's check collides) follows the tool frame, checked against the scene
and every link that does not hold it.
"""

from __future__ import annotations

import time

import numpy as np
import pybullet as pb
from scipy.spatial.transform import Rotation

from forkful.robots.models.registry import load_robot
from forkful.robots.models.utensils import tool_box
from forkful.robots.simulation.layouts import layout_for
from forkful.robots.simulation.pybullet_world import PyBulletWorld
from forkful.robots.simulation.safety_rules import (
    Allowance,
    SafetyConfig,
    SafetyReport,
    Violation,
    derivatives,
)
from forkful.robots.simulation.scene import add_scene


class SafetyChecker:
    """Checks trajectories of one robot model in its scene (one PyBullet client)."""

    def __init__(self, model: str, config: SafetyConfig | None = None,
                 utensil: str = "spoon") -> None:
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
        self.utensil = utensil
        self._tool: tuple[int, np.ndarray, set[int]] | None = None
        box = tool_box(model, utensil)
        if box is not None:
            T_box, size = box.placement()
            shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=(size / 2).tolist(),
                                            physicsClientId=cid)
            body = pb.createMultiBody(0, shape, physicsClientId=cid)
            self._tool = (body, T_box, self._holding_links())

    def _holding_links(self) -> set[int]:
        """The PyBullet links that hold the utensil: on the tool frame's joint, the joint
        before it or one after it (as the transfer's check leaves them out)."""
        pin_model = self.model.model
        tool_joint = pin_model.frames[pin_model.getFrameId(self.model.tool_frame)].parentJoint
        parents = pin_model.parents
        out = set()
        for name, i in self.arm.link_index.items():
            if not pin_model.existFrame(name):
                continue
            j = pin_model.frames[pin_model.getFrameId(name)].parentJoint
            if j == tool_joint or parents[tool_joint] == j or parents[j] == tool_joint:
                out.add(i)
        return out

    def _pose(self, q: np.ndarray) -> None:
        """The arm at ``q`` [rad], its utensil with it."""
        self.arm.reset(q)
        if self._tool is not None:
            body, T_box, _ = self._tool
            T = self.model.fk(q) @ T_box
            pb.resetBasePositionAndOrientation(
                body, T[:3, 3].tolist(), Rotation.from_matrix(T[:3, :3]).as_quat().tolist(),
                physicsClientId=self.world.client)

    def _tool_contacts(self) -> list[str]:
        """The utensil's contacts as posed: ``self:UTENSIL/link``, ``scene:UTENSIL/object``."""
        if self._tool is None:
            return []
        body, _, holding = self._tool
        cid, out = self.world.client, []
        for c in pb.getClosestPoints(body, self.arm.body, 0.0, physicsClientId=cid):
            if c[8] < 0.0 and c[4] not in holding:
                out.append(f"self:{self.utensil}/{self.link_names.get(c[4], str(c[4]))}")
        for name, other in self.bodies.items():
            if any(c[8] < 0.0 for c in pb.getClosestPoints(body, other, 0.0,
                                                           physicsClientId=cid)):
                out.append(f"scene:{self.utensil}/{name}")
        return out

    def close(self) -> None:
        self.world.close()

    def _contacts(self) -> list[str]:
        """The contacts of the arm as posed: ``self:a/b`` or ``scene:link/object``."""
        cid = self.world.client
        pb.performCollisionDetection(physicsClientId=cid)
        tool = -2 if self._tool is None else self._tool[0]
        out = []
        for c in pb.getContactPoints(bodyA=self.arm.body, physicsClientId=cid):
            if c[8] >= 0.0 or c[2] == tool:  # near misses are not contacts; the utensil's
                continue  # own are found below
            a = self.link_names.get(c[3], str(c[3]))
            if c[2] == self.arm.body:
                out.append(f"self:{a}/{self.link_names.get(c[4], str(c[4]))}")
            else:
                out.append(f"scene:{a}/{self.names.get(c[2], 'object')}")
        return out + self._tool_contacts()

    def allowance(self, times: np.ndarray, positions: np.ndarray) -> Allowance:
        """What the demonstration ``positions`` (n, dof) [rad] at ``times`` [s] itself
        does: every contact it makes at some sample, and each joint's peak speed and
        acceleration (see :class:`Allowance`)."""
        q = np.asarray(positions, dtype=float)
        found: set[str] = set()
        for qi in q:
            self._pose(qi)
            found.update(self._contacts())
        v, a = derivatives(np.asarray(times, dtype=float), q)
        return Allowance(frozenset(found), np.abs(v).max(axis=0),
                         np.abs(a).max(axis=0) if len(a) else np.zeros(q.shape[1]))

    def limits(self) -> tuple[np.ndarray, np.ndarray]:
        """The velocity [rad/s] and acceleration [rad/s²] limits checked, scaled."""
        m, c = self.model, self.config
        return m.velocity_limits * c.velocity_scale, m.acceleration_limits * c.acceleration_scale

    def check(self, times: np.ndarray, positions: np.ndarray,
              allowance: Allowance | None = None) -> SafetyReport:
        """Check positions (n, dof) [rad] at times [s]; collisions at every sample. With
        an ``allowance`` (:meth:`allowance` of the demonstration), its contacts are not
        collisions and no joint is held below its peaks."""
        start = time.perf_counter()
        t = np.asarray(times, dtype=float)
        q = np.asarray(positions, dtype=float)
        t_rel = t - t[0]
        names, m = self.model.joint_names, self.model
        out: dict[str, Violation] = {}
        allowance = allowance or Allowance()
        v_max, a_max = self.limits()
        tolerance = 1 + 1e-6
        if allowance.velocity is not None:
            v_max = np.maximum(v_max, allowance.velocity * tolerance)
        if allowance.acceleration is not None:
            a_max = np.maximum(a_max, allowance.acceleration * tolerance)

        def first(kind: str, mask: np.ndarray, message) -> None:
            hits = np.argwhere(mask)
            if hits.size and kind not in out:
                i, j = (int(v) for v in hits[0])
                out[kind] = Violation(kind, float(t_rel[i]), message(i, j), names[j])

        first("joint_limit", (q < m.lower) | (q > m.upper), lambda i, j: (
            f"{names[j]} leaves its range [{m.lower[j]:.2f}, {m.upper[j]:.2f}] rad at "
            f"t = {t_rel[i]:.1f} s ({q[i, j]:.2f} rad)"))
        v, a = derivatives(t, q)
        first("velocity", np.vstack([np.abs(v) > v_max, np.zeros((1, m.dof), bool)]),
              lambda i, j: f"{names[j]} exceeds {v_max[j]:.1f} rad/s at t = {t_rel[i]:.1f} s "
                           f"({abs(v[i, j]):.2f} rad/s)")
        if len(t) > 2:
            first("acceleration", np.vstack([np.zeros((1, m.dof), bool), np.abs(a) > a_max,
                                             np.zeros((1, m.dof), bool)]),
                  lambda i, j: f"{names[j]} exceeds {a_max[j]:.1f} rad/s² at "
                               f"t = {t_rel[i]:.1f} s ({abs(a[i - 1, j]):.2f} rad/s²)")
        if self.config.collisions:
            for i, qi in enumerate(q):
                self._pose(qi)
                hit = next((c for c in self._contacts() if c not in allowance.contacts), None)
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
