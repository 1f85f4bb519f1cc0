"""One safety layer for every robot, simulation included: what a motion may command.

A motion is begun with its planned duration and ends when its ``with`` block does.
Inside it, every ``send`` is limited, in this order:

1. Joint positions within the limits, less ``position_margin`` [rad].
2. Joint speed within ``velocity_scale`` × the limits, and speeding up within
   ``acceleration_scale`` × the acceleration limits, from one control period to the
   next. Slowing down is never held back: a stop must always be possible. A step too
   big is shortened as a whole, so the tool keeps its direction.
3. Tool speed by forward kinematics: at most ``tool_speed`` (0.15 m/s), and at most
   ``tool_speed_near_mouth`` (0.06 m/s) within ``mouth_radius`` of the located
   mouth. A faster step is shortened along its own direction.

Beside the motion, a watchdog thread wakes every quarter control period. It stops
the robot when no ``send`` or ``heartbeat`` came for ``heartbeat_s`` (0.5 s), which
happens if the controller stalls or its client goes away. It also stops it when the
motion overruns ``overrun_factor`` × the plan + ``overrun_grace_s``. Only one motion
runs at a time; a second ``begin`` raises :class:`MotionConflictError` (HTTP 409).
``stop`` and ``estop`` always win. They stop the robot at once, and every later
``send`` of that motion is refused. An e-stop stays latched until ``reset_estop``.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from forkful.errors import MotionAbortedError, MotionConflictError
from forkful.robots.models.robot_model import RobotModel
from forkful.robots.robot import Robot


@dataclass(frozen=True)
class SafetyLimits:
    position_margin: float = 0.02  # [rad] kept from each joint limit
    velocity_scale: float = 0.5  # share of each joint's velocity limit
    acceleration_scale: float = 0.5  # share of each joint's acceleration limit
    tool_speed: float = 0.15  # [m/s]
    tool_speed_near_mouth: float = 0.06  # [m/s]
    mouth_radius: float = 0.10  # [m]
    heartbeat_s: float = 0.5  # [s]
    overrun_factor: float = 1.1
    overrun_grace_s: float = 0.5  # [s]


def _scale_into(dq: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """The largest s in [0, 1] with lo <= s·dq <= hi (lo <= 0 <= hi): shortening the whole
    step keeps the tool on its way, where clipping joints one by one would bend it."""
    s = 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        for bound in (np.where(dq > hi, hi / dq, 1.0), np.where(dq < lo, lo / dq, 1.0)):
            s = min(s, float(np.min(bound)))
    return max(0.0, s)


class Motion:
    """One motion: its plan [s], when it started, and how it ended."""

    def __init__(self, layer: SafetyLayer, plan_s: float, name: str,
                 client_heartbeat: bool = False) -> None:
        self.layer, self.plan_s, self.name = layer, float(plan_s), name
        self.started = layer.clock()
        self.last_beat = self.started
        #: A remote client must also beat (``client_beat``), e.g. a tablet holding "run".
        self.client_heartbeat = client_heartbeat
        self.last_client_beat = self.started
        self.state = "running"  # running | done | stopped | aborted
        self.reason = ""

    @property
    def deadline(self) -> float:
        c = self.layer.limits
        return self.started + c.overrun_factor * self.plan_s + c.overrun_grace_s

    def __enter__(self) -> Motion:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.layer._end(self)


class SafetyLayer:
    """Wraps a connected :class:`Robot`; ``send`` goes through the limits above."""

    def __init__(self, robot: Robot, limits: SafetyLimits | None = None,
                 clock: Callable[[], float] | None = None,
                 model: RobotModel | None = None) -> None:
        """``clock`` [s] defaults to the robot's own (:meth:`Robot.clock`): the wall clock
        for real arms, simulated time for a simulation. ``model``: the robot's model
        ending at the utensil it holds (default: its own tool frame); the tool speed
        caps hold at that tip, the point that reaches the mouth."""
        self.robot, self.limits = robot, limits or SafetyLimits()
        self.clock = clock or robot.clock
        self.model = model or robot.model
        self.dt = robot.config.control_period  # [s]
        self.mouth: np.ndarray | None = None  # [m] base frame, when located
        self.motion: Motion | None = None
        self.estopped = False
        self.events: list[tuple[float, str]] = []  # (time, what): stops and their reasons
        self._guard = threading.RLock()
        self._q_prev: np.ndarray | None = None
        self._dq_prev: np.ndarray | None = None
        #: The watchdog's passes so far, each every ``dt / 4`` [s] of wall time.
        self.watch_passes = 0
        self._watchdog = threading.Thread(target=self._watch, daemon=True,
                                          name="forkful-watchdog")
        self._closing = threading.Event()
        self._watchdog.start()

    @property
    def lock(self) -> threading.RLock:
        """Held while the layer talks to the robot: others sharing the robot take it too
        (one user of a connection, or of a PyBullet client, at a time)."""
        return self._guard

    # -- motions ----------------------------------------------------------------------
    def begin(self, plan_s: float, name: str = "motion", client_heartbeat: bool = False
              ) -> Motion:
        """Start a motion planned to last ``plan_s`` [s]; refused while one runs.

        With ``client_heartbeat``, the remote client that asked for it must call
        :meth:`client_beat` every ``heartbeat_s`` too, or the motion stops (its page
        closed, its network went away)."""
        with self._guard:
            if self.estopped:
                raise MotionAbortedError("the e-stop is latched: reset it before moving")
            if self.motion is not None:
                raise MotionConflictError(f"{self.motion.name!r} is running on "
                                          f"{self.model.name}; one motion at a time")
            self.motion = Motion(self, plan_s, name, client_heartbeat)
            # Continue from the last command (the measured joints lag it a little).
            last = self.robot.last_command
            q = last if last is not None else self.robot.read_state().q
            self._q_prev, self._dq_prev = np.array(q, dtype=float), np.zeros(self.model.dof)
            return self.motion

    def _end(self, motion: Motion) -> None:
        with self._guard:
            if motion.state == "running":
                motion.state = "done"
            if self.motion is motion:
                self.motion = None

    def heartbeat(self) -> None:
        """The controller is alive (``send`` counts as one)."""
        with self._guard:
            if self.motion is not None:
                self.motion.last_beat = self.clock()

    def client_beat(self) -> bool:
        """The remote client is still there; False when no motion waits for it."""
        with self._guard:
            motion = self.motion
            if motion is None or motion.state != "running" or not motion.client_heartbeat:
                return False
            motion.last_client_beat = self.clock()
            return True

    def _abort(self, state: str, reason: str) -> None:
        with self._guard:
            motion = self.motion
            self.robot.stop()
            self.events.append((self.clock(), reason))
            if motion is not None and motion.state == "running":
                motion.state, motion.reason = state, reason

    def stop(self, reason: str = "stopped by request") -> None:
        """Stop now; the running motion (if any) is over."""
        self._abort("stopped", reason)

    def estop(self, reason: str = "emergency stop") -> None:
        """Stop now and latch: no motion starts until :meth:`reset_estop`."""
        with self._guard:
            self.estopped = True
            self._abort("stopped", reason)

    def reset_estop(self) -> None:
        with self._guard:
            self.estopped = False

    # -- commands ---------------------------------------------------------------------
    def limit(self, q: np.ndarray) -> np.ndarray:
        """``q`` [rad] after the position, velocity, acceleration and tool-speed limits."""
        m, c, dt = self.model, self.limits, self.dt
        q = np.clip(np.asarray(q, dtype=float), m.lower + c.position_margin,
                    m.upper - c.position_margin)
        q_prev = self._q_prev if self._q_prev is not None else self.robot.read_state().q
        dq_prev = self._dq_prev if self._dq_prev is not None else np.zeros(m.dof)
        v_max = m.velocity_limits * c.velocity_scale * dt
        a_max = m.acceleration_limits * c.acceleration_scale * dt * dt
        # Speeding up is capped; slowing down is not, so a stop can always win and a step
        # command lands on its target instead of overshooting and circling it.
        lo = np.maximum(np.where(dq_prev >= 0, -a_max, dq_prev - a_max), -v_max)
        hi = np.minimum(np.where(dq_prev >= 0, dq_prev + a_max, a_max), v_max)
        dq = (q - q_prev) * _scale_into(q - q_prev, lo, hi)
        p_prev = m.fk(q_prev)[:3, 3]
        for _ in range(3):  # FK is not linear: shorten, then check again
            p = m.fk(q_prev + dq)[:3, 3]
            near = self.mouth is not None and min(
                np.linalg.norm(p - self.mouth), np.linalg.norm(p_prev - self.mouth)
            ) < c.mouth_radius
            allowed = (c.tool_speed_near_mouth if near else c.tool_speed) * dt
            moved = float(np.linalg.norm(p - p_prev))
            if moved <= allowed * 1.001:
                break
            dq = dq * (allowed / moved)
        # The position limits hold even when braking in time was not possible.
        return np.clip(q_prev + dq, m.lower + c.position_margin, m.upper - c.position_margin)

    def send(self, q: np.ndarray) -> np.ndarray:
        """Limit ``q`` and command it; returns what was sent. Refused outside a motion."""
        with self._guard:
            motion = self.motion
            if motion is None or motion.state != "running":
                why = motion.reason if motion is not None else "no motion was begun"
                raise MotionAbortedError(f"not sending: {why}")
            motion.last_beat = self.clock()
            target = self.limit(q)
            sent = self.robot.send(target)
            self._dq_prev = sent - self._q_prev if self._q_prev is not None else None
            self._q_prev = sent
            return sent

    # -- the watchdog -----------------------------------------------------------------
    def _watch(self) -> None:
        while not self._closing.wait(self.dt / 4):
            with self._guard:
                self._check(self.clock())
                self.watch_passes += 1

    def _check(self, now: float) -> None:
        """One pass of the watchdog at ``now`` [s] on :attr:`clock`."""
        motion = self.motion
        if motion is not None and motion.state == "running":
            if now - motion.last_beat > self.limits.heartbeat_s:
                self._abort("aborted", f"watchdog: no command for "
                                       f"{self.limits.heartbeat_s:g} s")
            elif (motion.client_heartbeat
                  and now - motion.last_client_beat > self.limits.heartbeat_s):
                self._abort("aborted", f"watchdog: the client sent no heartbeat for "
                                       f"{self.limits.heartbeat_s:g} s")
            elif now > motion.deadline:
                self._abort("aborted", f"overrun: {now - motion.started:.2f} s against a "
                                       f"{motion.plan_s:.2f} s plan")

    def close(self) -> None:
        self._closing.set()
        self._watchdog.join(timeout=1)
