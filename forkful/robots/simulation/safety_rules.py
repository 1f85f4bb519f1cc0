"""What the simulation check holds a proposal to, and what it reports: the limits' scales,
each violation with a sentence a caretaker can read, and the allowance a real
demonstration earns.

Plain data and arithmetic, so the API and the store handle reports and notes without
loading PyBullet; :mod:`forkful.robots.simulation.safety` runs the check.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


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


@dataclass(frozen=True)
class Allowance:
    """What the demonstration itself does, which a real arm performed: its contacts in
    simulation (a fault of the model or its scene) and each joint's peak speed [rad/s]
    and acceleration [rad/s²]. A proposal is not held to a stricter standard than that
    real motion: these contacts are not collisions, and a joint's limit is at least
    the demonstration's own peak."""

    contacts: frozenset[str] = frozenset()
    velocity: np.ndarray | None = None
    acceleration: np.ndarray | None = None


def derivatives(t: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Velocities (n-1, dof) and accelerations (n-2, dof) by finite differences."""
    dt = np.diff(t)
    v = np.diff(q, axis=0) / dt[:, None]
    a = np.diff(v, axis=0) / ((dt[1:] + dt[:-1]) / 2)[:, None] if len(t) > 2 else \
        np.zeros((0, q.shape[1]))
    return v, a


def stretch_needed(times: np.ndarray, q: np.ndarray, velocity_limits: np.ndarray,
                   acceleration_limits: np.ndarray, margin: float = 0.9) -> float:
    """The least time stretch s >= 1 that keeps ``q`` (n, dof) [rad] at ``times`` [s]
    within ``margin`` of the joint velocity [rad/s] and acceleration [rad/s²] limits:
    speeds scale by 1/s, accelerations by 1/s²."""
    v, a = derivatives(np.asarray(times, float), np.asarray(q, float))
    need = [1.0]
    if len(v):
        need.append(float(np.max(np.abs(v) / (margin * velocity_limits))))
    if len(a):
        need.append(float(np.sqrt(np.max(np.abs(a) / (margin * acceleration_limits)))))
    return max(need)


def model_note(allowance: Allowance, model_names: list[str],
               limits: tuple[np.ndarray, np.ndarray]) -> str:
    """The sentence, said once per session, of what the demonstration itself does beyond
    the model: contacts, and speeds or accelerations over the model's limits."""
    own = sorted(c.split(":", 1)[1] for c in allowance.contacts if c.startswith("self:"))
    scene = sorted(c.split(":", 1)[1] for c in allowance.contacts if c.startswith("scene:"))
    parts = []
    if own:
        parts.append(f"the demonstration itself touches {', '.join(own)} in simulation: the "
                     "model's geometry is too large there")
    if scene:
        parts.append(f"the demonstration itself touches {', '.join(scene)} in simulation: "
                     "the simulated scene is not where it was recorded")
    for what, peak, limit, unit in (("speed", allowance.velocity, limits[0], "rad/s"),
                                    ("acceleration", allowance.acceleration, limits[1],
                                     "rad/s²")):
        if peak is None:
            continue
        over = [f"{model_names[j]} {peak[j]:.2f} > {limit[j]:.2f} {unit}"
                for j in range(len(limit)) if peak[j] > limit[j]]
        if over:
            parts.append(f"the demonstration itself exceeds the model's {what} limits "
                         f"({', '.join(over)})")
    if not parts:
        return ""
    return "; ".join(parts) + (" — the arm did this, so proposals are held to what it did "
                               "there, not to the model")
