"""The trajectory type every part of Forkful passes around.

A :class:`Trajectory` is a validated, immutable set of samples: strictly increasing
times [s] and an (n, dof) array of positions, in joint space [rad] or task space [m],
with the joint or axis names, the robot model it belongs to and where it came from.
Construction either succeeds completely or raises :class:`TrajectoryError`; a
half-built trajectory never exists.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, Literal

import numpy as np

from forkful.errors import TrajectoryError
from forkful.robots.models.registry import joint_names as robot_joint_names
from forkful.robots.models.registry import load_robot, robot_spec

#: The fewest samples a trajectory may have (the smoothing step needs a cubic's worth).
MIN_SAMPLES = 4
#: Bounds on what a sample may hold: no robot or screen is that large, and beyond them
#: the smoothing step's squares overflow. Times allow Unix epoch stamps [s].
MAX_VALUE = 1e6
MAX_TIME = 1e12

Space = Literal["joint", "task"]


class Source(StrEnum):
    """How a trajectory came to be."""

    KINESTHETIC = "kinesthetic"
    UPLOAD = "upload"
    GENERATED = "generated"
    RETARGETED = "retargeted"
    COMBINED = "combined"  # several demonstrations made one (multi_demo.py)


def parse_source(value: str | Source) -> Source:
    """``value`` as a :class:`Source`; the error names the valid choices."""
    try:
        return Source(value)
    except ValueError:
        valid = ", ".join(s.value for s in Source)
        raise TrajectoryError(f"unknown source {value!r}; choose one of: {valid}") from None


def validate_times(times: Any) -> np.ndarray:
    """``times`` as a read-only float array [s]: finite, 1-D, strictly increasing, n >= 4."""
    try:
        t = np.array(times, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TrajectoryError(f"times must be numbers: {exc}") from None
    if t.ndim != 1:
        raise TrajectoryError(f"times must be a 1-D list, got shape {t.shape}")
    if t.size < MIN_SAMPLES:
        raise TrajectoryError(f"a trajectory needs at least {MIN_SAMPLES} samples, got {t.size}")
    # Each check looks for the first bad entry only once it knows there is one.
    if not np.isfinite(t).all():
        i = int(np.flatnonzero(~np.isfinite(t))[0])
        raise TrajectoryError(f"times[{i}] is {t[i]}: every time must be finite")
    steps = np.diff(t)
    if steps.min() <= 0:
        i = int(np.flatnonzero(steps <= 0)[0])
        raise TrajectoryError(
            f"times must be strictly increasing: times[{i + 1}] = {float(t[i + 1]):.10g} "
            f"follows times[{i}] = {float(t[i]):.10g}"
        )
    if max(-t[0], t[-1]) > MAX_TIME:  # (t is increasing: its ends are its extremes)
        i = int(np.flatnonzero(np.abs(t) > MAX_TIME)[0])
        raise TrajectoryError(f"times[{i}] is {float(t[i]):.6g} s: times must lie "
                              f"within ±{MAX_TIME:.0e} s")
    t.flags.writeable = False
    return t


def validate_values(values: Any, n: int, what: str = "positions") -> np.ndarray:
    """``values`` as a read-only finite (n, k) float array."""
    try:
        v = np.array(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TrajectoryError(f"{what} must be a table of numbers (rows of equal length): "
                              f"{exc}") from None
    if v.ndim == 1 and n > 0 and v.size == n:
        v = v.reshape(n, 1)
    if v.ndim != 2:
        raise TrajectoryError(f"{what} must be an (n, dof) table, got shape {v.shape}")
    if v.shape[0] != n:
        raise TrajectoryError(f"{what} has {v.shape[0]} rows but there are {n} times")
    if v.shape[1] < 1:
        raise TrajectoryError(f"{what} needs at least one column")
    if not np.isfinite(v).all():
        i, j = (int(x) for x in np.argwhere(~np.isfinite(v))[0])
        raise TrajectoryError(f"{what}[{i}][{j}] is {v[i, j]}: every value must be finite")
    if max(-v.min(), v.max()) > MAX_VALUE:
        i, j = (int(x) for x in np.argwhere(np.abs(v) > MAX_VALUE)[0])
        raise TrajectoryError(f"{what}[{i}][{j}] is {float(v[i, j]):.6g}: values must lie "
                              f"within ±{MAX_VALUE:.0e} (rad, m or px)")
    v.flags.writeable = False
    return v


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Timed samples of a robot's joints [rad] or of task-space axes [m].

    ``times`` (n,) [s], strictly increasing; ``positions`` (n, dof); ``names`` (dof);
    ``robot`` a registry name or ``None`` for a robot-free path (the 2D world);
    ``source`` one of :class:`Source`; ``space`` ``"joint"`` or ``"task"``.
    """

    times: np.ndarray
    positions: np.ndarray
    names: tuple[str, ...] = ()
    robot: str | None = None
    source: Source = Source.GENERATED
    space: Space = "joint"
    name: str = ""
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        times = validate_times(self.times)
        positions = validate_values(self.positions, times.size)
        dof = positions.shape[1]
        if self.space not in ("joint", "task"):
            raise TrajectoryError(f"unknown space {self.space!r}; choose one of: joint, task")
        source = parse_source(self.source)
        names = tuple(str(n) for n in self.names)
        if self.robot is not None:
            robot_spec(self.robot)  # raises UnknownRobotError naming the choices
            if self.space == "joint":
                joint_names = list(robot_joint_names(self.robot))
                if dof != len(joint_names):
                    raise TrajectoryError(
                        f"{self.robot} has {len(joint_names)} joints "
                        f"({', '.join(joint_names)}) but the positions have {dof} columns"
                    )
                if names and list(names) != joint_names:
                    raise TrajectoryError(
                        f"joint names {list(names)} do not match {self.robot}'s "
                        f"{joint_names} (same order)"
                    )
                names = names or tuple(joint_names)
        if not names:
            prefix = "q" if self.space == "joint" else "x"
            names = tuple(f"{prefix}{i}" for i in range(dof))
        if len(names) != dof:
            raise TrajectoryError(f"{len(names)} names for {dof} columns: {list(names)}")
        if len(set(names)) != len(names):
            raise TrajectoryError(f"names must be unique: {list(names)}")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "positions", positions)
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "source", source)

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.times.size)

    @property
    def dof(self) -> int:
        """Number of columns (joints or axes)."""
        return int(self.positions.shape[1])

    @property
    def duration(self) -> float:
        """Last time minus first time [s]."""
        return float(self.times[-1] - self.times[0])

    def replace(self, **changes: Any) -> Trajectory:
        """A validated copy with some fields changed (``positions=...``, ``source=...``)."""
        fields = {
            "times": self.times, "positions": self.positions, "names": self.names,
            "robot": self.robot, "source": self.source, "space": self.space,
            "name": self.name, "meta": dict(self.meta),
        }
        fields.update(changes)
        return Trajectory(**fields)

    def rebased(self) -> Trajectory:
        """The same trajectory with times shifted to start at 0 s."""
        return self.replace(times=self.times - self.times[0])

    def resample(self, rate_hz: float | None = None, n: int | None = None,
                 method: Literal["linear", "cubic"] = "linear") -> Trajectory:
        """Uniformly timed copy over the same span, at ``rate_hz`` [Hz] or with ``n`` samples.

        ``linear`` never overshoots the data; ``cubic`` is a natural cubic spline
        through every sample (smooth velocities, may overshoot slightly).
        """
        if (rate_hz is None) == (n is None):
            raise TrajectoryError("resample takes exactly one of rate_hz or n")
        t0 = float(self.times[0])
        if rate_hz is not None:
            if not np.isfinite(rate_hz) or rate_hz <= 0:
                raise TrajectoryError(f"rate_hz must be positive, got {rate_hz}")
            count = int(np.floor(self.duration * rate_hz + 1e-9)) + 1
            t_new = t0 + np.arange(count) / rate_hz
        else:
            count = int(n)  # type: ignore[arg-type]
            t_new = np.linspace(t0, float(self.times[-1]), max(count, 0))
        if count < MIN_SAMPLES:
            raise TrajectoryError(
                f"resampling gives {count} samples; at least {MIN_SAMPLES} are needed"
            )
        if method == "linear":
            values = np.column_stack(
                [np.interp(t_new, self.times, self.positions[:, k]) for k in range(self.dof)]
            )
        elif method == "cubic":
            from scipy.interpolate import CubicSpline

            values = CubicSpline(self.times, self.positions, axis=0, bc_type="natural")(t_new)
        else:
            raise TrajectoryError(f"unknown method {method!r}; choose one of: linear, cubic")
        return self.replace(times=t_new, positions=values)

    def check_joint_limits(self, tolerance: float = 1e-3) -> None:
        """Raise :class:`TrajectoryError` naming the joint, the sample and the limit if a
        joint trajectory of a known robot leaves that robot's range (± ``tolerance`` [rad])."""
        if self.robot is None or self.space != "joint":
            return
        model = load_robot(self.robot)
        lower, upper = model.lower - tolerance, model.upper + tolerance
        bad = np.argwhere((self.positions < lower) | (self.positions > upper))
        if bad.size:
            i, j = (int(v) for v in bad[0])
            raise TrajectoryError(
                f"{self.names[j]} is {float(self.positions[i, j]):.4g} rad at sample {i} "
                f"(t = {float(self.times[i] - self.times[0]):.2f} s), outside {self.robot}'s "
                f"range [{float(model.lower[j]):.4g}, {float(model.upper[j]):.4g}] rad")

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (the file format: :mod:`forkful.teaching.formats.trajectory_io`)."""
        return {
            "kind": "trajectory",
            "name": self.name,
            "robot": self.robot,
            "source": self.source.value,
            "space": self.space,
            "names": list(self.names),
            "times": self.times.tolist(),
            "positions": self.positions.tolist(),
            "meta": self.meta,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Trajectory:
        """Inverse of :meth:`to_dict`; missing ``times``/``positions`` is a TrajectoryError."""
        if not isinstance(data, dict):
            raise TrajectoryError("a trajectory must be a JSON object")
        missing = [k for k in ("times", "positions") if k not in data]
        if missing:
            raise TrajectoryError(f"trajectory is missing {', '.join(missing)}")
        return cls(
            times=data["times"],
            positions=data["positions"],
            names=tuple(data.get("names") or ()),
            robot=data.get("robot"),
            source=data.get("source", Source.UPLOAD),
            space=data.get("space", "joint"),
            name=str(data.get("name", "")),
            meta=dict(data.get("meta") or {}),
        )
