"""What every task loop shares: one arm, one safety layer, a control clock and a log.

A task (feeding, plating) is a state machine that moves a connected
:class:`forkful.robots.robot.Robot`. Every joint command goes through the safety layer
(:mod:`forkful.robots.safety_layer`); each move is one motion with a planned duration,
under the watchdog. Cartesian moves go through the pose tracker, one cycle per control
period; joint moves and joint replays step straight through the layer.

``stop()`` ends the run at the next cycle and holds the arm. ``estop()`` also holds
the arm at once, from the caller's thread. Every transition is logged with the
control time [s] and the reason, and sent to ``on_event``.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from forkful.errors import ForkfulError, MotionAbortedError
from forkful.robots.control.pose_tracker import PoseTracker, TrackerConfig
from forkful.robots.models.robot_model import RobotModel
from forkful.robots.robot import Robot
from forkful.robots.safety_layer import Motion, SafetyLayer, SafetyLimits
from forkful.robots.simulation.replay import sample


@dataclass
class Transition:
    t: float  # [s] control time
    state: str
    note: str = ""


@dataclass
class LoopStatus:
    """The state now, the tool's target [m] and the transition log."""

    state: str = "idle"
    target: list[float] = field(default_factory=list)
    log: list[Transition] = field(default_factory=list)


class Halt(Exception):
    """The run was stopped (or e-stopped) from outside."""


class ArmLoop:
    """The shared plumbing of a task loop on ``robot``; subclasses write ``run``."""

    status: LoopStatus

    def __init__(self, robot: Robot, tracker: TrackerConfig,
                 on_event: Callable[[str, dict[str, Any]], None] | None = None,
                 step_physics: Callable[[], None] | None = None,
                 limits: SafetyLimits | None = None, realtime: bool = False,
                 clock: Callable[[], float] | None = None,
                 model: RobotModel | None = None) -> None:
        """``step_physics`` moves a simulation on one period after each command (default:
        ``robot.advance`` where the robot has it). ``clock`` is the safety layer's
        (default: the robot's own). ``realtime`` paces cycles to the wall clock.
        ``model``: the robot's model ending where the task's utensil ends (default: the
        robot's own), whose tool the Cartesian moves steer."""
        self.robot = robot
        self.model = model or robot.model
        self.rate = 1.0 / robot.config.control_period  # [Hz]
        self.tracker = PoseTracker(self.model, tracker)
        self.on_event = on_event or (lambda _kind, _data: None)
        advance = getattr(robot, "advance", None)  # a simulation moves on by itself
        self.step_physics = step_physics or (
            (lambda: advance(robot.config.control_period)) if advance else None)
        self.realtime = realtime
        self._halt = threading.Event()
        self._estop = False
        self._lock = threading.Lock()
        self.layer = SafetyLayer(robot, limits, clock, self.model)
        self.q = robot.read_state().q
        self.clock = 0.0  # [s] control time since the start

    # -- control from outside ----------------------------------------------------------
    def stop(self) -> None:
        """End the run at the next control cycle; the arm holds where it is."""
        self._halt.set()

    def estop(self) -> None:
        """Emergency stop: hold the arm now (from this thread) and end the run."""
        self._estop = True
        self._halt.set()
        self.layer.stop("emergency stop")

    # -- hooks -------------------------------------------------------------------------
    def event_fields(self) -> dict[str, Any]:
        """What every ``state`` event carries beside the state, time and note."""
        return {}

    def tick_fields(self) -> dict[str, Any]:
        """What every 10 Hz ``tick`` event carries beside the time, joints and target."""
        return {}

    def after_send(self) -> None:
        """Called after every command (the task's world follows the arm here)."""

    # -- logging -----------------------------------------------------------------------
    def _enter(self, state: str, note: str = "") -> None:
        self.status.state = state
        entry = Transition(round(self.clock, 3), state, note)
        self.status.log.append(entry)
        self.on_event("state", {"state": state, "t": entry.t, "note": note,
                                **self.event_fields()})

    def _note(self, note: str) -> None:
        """A log line in the current state (no transition)."""
        self.status.log.append(Transition(round(self.clock, 3), self.status.state, note))

    def _finish(self, body: Callable[[], str]) -> None:
        """Run ``body`` (it returns the "done" note); stops and failures end in their
        state with the reason, and the layer is closed."""
        try:
            self._enter("done", body())
        except Halt:
            self.layer.stop("emergency stop" if self._estop else "stopped")
            self._enter("estopped" if self._estop else "stopped")
        except ForkfulError as exc:
            self.layer.stop(str(exc))
            self._enter("failed", str(exc))
        finally:
            self.layer.close()

    # -- cycles ------------------------------------------------------------------------
    def _tick(self) -> None:
        self.clock += 1.0 / self.rate
        if round(self.clock * self.rate) % max(1, int(self.rate / 10)) == 0:
            self.on_event("tick", {"t": round(self.clock, 2), "q": self.q.tolist(),
                                   "target": self.status.target, **self.tick_fields()})
        if self.realtime:
            time.sleep(1.0 / self.rate)

    def _send(self, q: np.ndarray) -> None:
        """Through the safety layer; then the simulation (if any) moves on a period."""
        with self._lock:
            if self._halt.is_set():
                raise Halt
            try:
                self.q = self.layer.send(q)
            except MotionAbortedError as exc:
                raise Halt if self._halt.is_set() else ForkfulError(str(exc)) from None
            if self.step_physics is not None:
                self.step_physics()
        self.after_send()

    def _cycle(self, T_target: np.ndarray) -> str:
        """One control period toward ``T_target``: track, send, advance; returns status."""
        if self._halt.is_set():
            raise Halt
        step = self.tracker.step(self.q, T_target)
        self.status.target = T_target[:3, 3].round(4).tolist()
        self._send(step.q)
        self._tick()
        if step.status == "stuck":
            raise ForkfulError(f"the arm cannot get there: {step.reason}")
        return step.status

    def _joint_step(self, q: np.ndarray) -> None:
        """One control period commanding joints ``q`` [rad] (the layer caps the step)."""
        if self._halt.is_set():
            raise Halt
        self._send(q)
        self._tick()

    def _motion(self, plan_s: float, name: str) -> Motion:
        """One safety-layer motion (one at a time, watchdog, overrun limit)."""
        return self.layer.begin(plan_s, name=name)

    # -- moves -------------------------------------------------------------------------
    def _track(self, target_fn: Callable[[], np.ndarray], plan_s: float, name: str,
               limit_s: float = 60.0) -> None:
        """Track the pose ``target_fn()`` (4x4, read each cycle) until reached."""
        with self._motion(plan_s, name):
            for _ in range(int(limit_s * self.rate)):
                if self._cycle(target_fn()) == "reached":
                    return
        raise ForkfulError(f"did not arrive within {limit_s:.0f} s")

    def _joint_move(self, q_goal: np.ndarray, limit_s: float = 30.0,
                    name: str = "move_to_ready") -> None:
        """Straight to ``q_goal`` [rad] in joint space (the layer caps each period)."""
        limits = self.layer.limits
        v = self.model.velocity_limits * limits.velocity_scale  # [rad/s]
        a = self.model.acceleration_limits * limits.acceleration_scale  # [rad/s²]
        d = np.abs(q_goal - self.q)
        # Speeding up is capped (slowing down is not): the time at most, doubled.
        joints = float(np.max(np.where(d > v * v / a, d / v + v / a, 2 * np.sqrt(d / a))))
        # ... and the tool's speed cap along the joint-space line [m / (m/s)].
        tips = np.array([self.model.fk(self.q + (q_goal - self.q) * s)[:3, 3]
                         for s in np.linspace(0.0, 1.0, 33)])
        tool = float(np.sum(np.linalg.norm(np.diff(tips, axis=0), axis=1))) / limits.tool_speed
        plan = max(joints, tool) * 2.0 + 2.0
        with self._motion(plan, name):
            for _ in range(int(limit_s * self.rate)):
                self._joint_step(q_goal)
                if np.abs(self.q - q_goal).max() < 1e-6:
                    return
        raise ForkfulError(f"did not reach the {name.replace('_', ' ')} pose within "
                           f"{limit_s:.0f} s")

    def _replay(self, times: np.ndarray, q: np.ndarray, name: str,
                each: Callable[[float], None] | None = None) -> None:
        """Joints ``q`` (n, dof) [rad] at ``times`` [s], at the control rate; ``each``
        is told the replay time after every period."""
        with self._motion(1.2 * float(times[-1] - times[0]) + 2.0, name):
            for k in range(int((times[-1] - times[0]) * self.rate) + 2):
                t = times[0] + k / self.rate
                self._joint_step(sample(times, q, t))
                if each is not None:
                    each(t)

    def _slowdown(self, times: np.ndarray, q: np.ndarray) -> float:
        """The least time stretch (>= 1) keeping ``q`` inside 90 % of the layer's joint
        speed, joint acceleration and tool speed caps (speeds scale by 1/s, accelerations
        by 1/s²), so the layer never has to bend the path."""
        limits, m = self.layer.limits, self.model
        dt = np.diff(times)
        v = np.diff(q, axis=0) / dt[:, None]
        a = np.diff(v, axis=0) / (0.5 * (dt[1:] + dt[:-1]))[:, None]
        tips = np.array([m.fk(row)[:3, 3] for row in q])
        tool = np.linalg.norm(np.diff(tips, axis=0), axis=1) / dt
        need = [1.0, float(np.max(np.abs(v) / (0.9 * limits.velocity_scale
                                               * m.velocity_limits))),
                float(np.max(tool)) / (0.9 * limits.tool_speed)]
        if len(a):
            need.append(float(np.sqrt(np.max(np.abs(a) / (
                0.9 * limits.acceleration_scale * m.acceleration_limits)))))
        return max(need)

    def _hold(self, seconds: float, name: str = "hold") -> None:
        """Hold the tool where it is for ``seconds`` [s]."""
        here = self.model.fk(self.q)
        with self._motion(seconds + 1.0, name):
            for _ in range(int(seconds * self.rate)):
                self._cycle(here)
