"""Connected robots for the REST API: drivers behind the safety layer, recording, and
executing a checked proposal.

One driver per robot model, of any registered kind (``sim`` or a real driver). Each
runs behind its own :class:`forkful.robots.safety_layer.SafetyLayer`.
- **Record**: sample ``read_state`` at a fixed rate until stopped, then store the
  samples as a kinesthetic demonstration.
- **Execute**: replay a proposal that passed the simulation check, after an explicit
  confirm. The arm first moves to the proposal's start, then streams the samples at
  the driver's control period, as one motion: one at a time, under the watchdog and
  the overrun limit.
- **Stop**: stop everything (drivers and feeding), ahead of anything else.

A ``sim`` driver's physics advances in real time in its own thread, so it behaves as
a robot does.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from forkful.errors import (
    ConflictError,
    ForkfulError,
    MotionAbortedError,
    MotionConflictError,
    NotFoundError,
    PermissionDeniedError,
)
from forkful.robots.robot import Robot, RobotConnectionError, make_config, make_robot
from forkful.robots.safety_layer import SafetyLayer, SafetyLimits
from forkful.robots.simulation.replay import sample
from forkful.robots.simulation.sim_config import SimRobotConfig
from forkful.server.schemas.core import DemonstrationSummary
from forkful.server.services.teaching_service import TeachingService
from forkful.teaching.trajectory import Source, Trajectory

if TYPE_CHECKING:  # PyBullet loads when a simulated arm connects, not with the API
    from forkful.robots.simulation.sim_robot import SimRobot


@dataclass
class Connected:
    kind: str
    robot: Robot
    layer: SafetyLayer
    recording: list[tuple[float, np.ndarray]] | None = None
    record_name: str = ""
    threads: list[threading.Thread] = field(default_factory=list)
    stop_threads: threading.Event = field(default_factory=threading.Event)
    last_motion: dict[str, Any] = field(default_factory=dict)
    motion_owner: int | None = None  # the token that started the running motion


class DriverService:
    def __init__(self, teaching: TeachingService, limits: SafetyLimits | None = None) -> None:
        self.teaching, self.limits = teaching, limits or SafetyLimits()
        self.drivers: dict[str, Connected] = {}
        self._guard = threading.Lock()

    def _get(self, name: str) -> Connected:
        if name not in self.drivers:
            known = ", ".join(sorted(self.drivers)) or "none"
            raise NotFoundError(f"no driver is connected for {name!r} (connected: {known}); "
                                f"POST /api/robots/{name}/connect first")
        return self.drivers[name]

    # -- connections ------------------------------------------------------------------
    def connect(self, name: str, kind: str, options: dict[str, Any]) -> dict[str, Any]:
        with self._guard:
            if name in self.drivers:
                raise ConflictError(f"{name} already has a {self.drivers[name].kind} driver; "
                                    "disconnect it first")
            robot = make_robot(make_config(kind, name, **options))
            robot.connect()
            entry = Connected(kind, robot, SafetyLayer(robot, self.limits))
            if isinstance(robot.config, SimRobotConfig):  # it has no motors to keep time
                entry.threads.append(self._spawn(entry, self._physics, robot))
            self.drivers[name] = entry
        return self.status(name)

    @staticmethod
    def _spawn(entry: Connected, target: Any, *args: Any) -> threading.Thread:
        thread = threading.Thread(target=target, args=(entry, *args), daemon=True)
        thread.start()
        return thread

    def _physics(self, entry: Connected, robot: SimRobot) -> None:
        period = robot.config.control_period
        while not entry.stop_threads.wait(period):
            with entry.layer.lock:
                robot.advance(period)

    def disconnect(self, name: str) -> None:
        with self._guard:
            entry = self._get(name)
            entry.layer.stop("disconnecting")
            entry.stop_threads.set()
            for thread in entry.threads:
                thread.join(timeout=2)
            entry.layer.close()
            entry.robot.disconnect()
            del self.drivers[name]

    def status(self, name: str) -> dict[str, Any]:
        entry = self._get(name)
        try:
            with entry.layer.lock:  # one user of the robot's connection at a time
                state = entry.robot.read_state()
            q, t, teach = state.q.tolist(), state.time, state.teach_mode
            error = ""
        except ForkfulError as exc:
            q, t, teach, error = [], 0.0, False, str(exc)
        motion = entry.layer.motion
        caps = entry.robot.capabilities
        return {"type": entry.kind, "connected": entry.robot.is_connected, "q": q, "time": t,
                "teach_mode": teach, "error": error, "estopped": entry.layer.estopped,
                "capabilities": {"velocities": caps.velocities, "timestamps": caps.timestamps,
                                 "teach_mode": caps.teach_mode,
                                 "streaming_hz": caps.streaming_hz},
                "motion": ({"name": motion.name, "state": motion.state, "reason": motion.reason}
                           if motion is not None else entry.last_motion or None),
                "recording": (None if entry.recording is None
                              else {"name": entry.record_name, "samples": len(entry.recording)})}

    def all_status(self) -> dict[str, dict[str, Any]]:
        return {name: self.status(name) for name in sorted(self.drivers)}

    # -- teaching and recording ---------------------------------------------------------
    def teach_mode(self, name: str, enabled: bool) -> dict[str, Any]:
        entry = self._get(name)
        if entry.layer.motion is not None:
            raise MotionConflictError(f"{name} is moving ({entry.layer.motion.name}); stop it "
                                      "before switching teach mode")
        with entry.layer.lock:
            entry.robot.set_teach_mode(enabled)
        return self.status(name)

    def record_start(self, name: str, demo_name: str, rate_hz: float) -> dict[str, Any]:
        entry = self._get(name)
        if entry.recording is not None:
            raise ConflictError(f"{name} is already recording {entry.record_name!r}")
        entry.recording, entry.record_name = [], demo_name or f"recorded on {name}"
        entry.threads.append(self._spawn(entry, self._record, rate_hz))
        return self.status(name)

    def _record(self, entry: Connected, rate_hz: float) -> None:
        period, start = 1.0 / rate_hz, time.monotonic()
        k = 0
        while entry.recording is not None and not entry.stop_threads.is_set():
            with entry.layer.lock:
                state = entry.robot.read_state()
            if entry.recording is not None:
                entry.recording.append((time.monotonic() - start, state.q.copy()))
            k += 1
            time.sleep(max(0.0, start + k * period - time.monotonic()))

    def record_stop(self, name: str) -> DemonstrationSummary:
        entry = self._get(name)
        samples, entry.recording = entry.recording, None
        if samples is None:
            raise ConflictError(f"{name} is not recording; POST .../record/start first")
        if len(samples) < 4:
            raise ConflictError(f"only {len(samples)} samples were recorded; a demonstration "
                                "needs at least 4 (record for longer)")
        times = np.array([t for t, _ in samples])
        return self.teaching.add_demonstration(Trajectory(
            times=times - times[0], positions=np.array([q for _, q in samples]), robot=name,
            source=Source.KINESTHETIC, name=entry.record_name))

    # -- executing a checked proposal ---------------------------------------------------
    def heartbeat(self, name: str, token_id: int | None = None) -> dict[str, Any]:
        """The client holding a motion ("hold to run") is still there. Only the token that
        started the motion can keep it alive: a dead-man switch held by anyone else is
        no dead-man switch."""
        entry = self._get(name)
        if entry.motion_owner is not None and token_id != entry.motion_owner:
            raise PermissionDeniedError("only the client that started this motion may send "
                                        "its heartbeat")
        if not entry.layer.client_beat():
            raise ConflictError(f"no motion on {name} is waiting for a client heartbeat")
        return self.status(name)

    def execute(self, session_id: int, n: int, name: str, confirm: bool,
                hold_to_run: bool = False, token_id: int | None = None) -> dict[str, Any]:
        """Run proposal ``n`` of a session, behind the gates (:meth:`_gate`)."""
        self._gate(name, confirm)
        session = self.teaching.get_session(session_id)
        if session.robot != name:
            raise ConflictError(f"session {session_id} is for {session.robot}, not {name}")
        proposal = self.teaching.get_proposal(session_id, n)
        self._gate(name, confirm, f"proposal {n}", proposal.safety, proposal.safety_reason)
        return self.execute_samples(name, f"session {session_id} proposal {n}",
                                    np.array(proposal.times), np.array(proposal.positions),
                                    hold_to_run, token_id)

    def execute_skill(self, name: str, skill: str, times: np.ndarray, positions: np.ndarray,
                      safety: str, safety_reason: str, confirm: bool,
                      hold_to_run: bool = False, token_id: int | None = None) -> dict[str, Any]:
        """Run a skill version's joints, behind the gates a proposal has."""
        self._gate(name, confirm, skill, safety, safety_reason)
        return self.execute_samples(name, skill, times, positions, hold_to_run, token_id)

    def _gate(self, name: str, confirm: bool, what: str = "", safety: str = "safe",
              safety_reason: str = "") -> None:
        """What every motion needs first: ``confirm``, a connected driver, and (for
        ``what``) a passed simulation check. Hold-to-run and the safety layer follow."""
        if not confirm:
            raise ForkfulError("the robot will really move: send \"confirm\": true to execute")
        self._get(name)
        if safety != "safe":
            why = f": {safety_reason}" if safety_reason else ""
            raise ConflictError(f"{what} has not passed the simulation check (safety: "
                                f"{safety}{why}); only checked motions run")

    def execute_samples(self, name: str, label: str, times: np.ndarray, positions: np.ndarray,
                        hold_to_run: bool = False, token_id: int | None = None
                        ) -> dict[str, Any]:
        """Move to the first sample, then stream them at the control period: one motion."""
        entry = self._get(name)
        times = times - times[0]
        with entry.layer.lock:
            q_now = entry.robot.read_state().q
        m, limits = entry.robot.model, self.limits
        if positions.shape[1] != m.dof:
            raise ConflictError(f"{label} has {positions.shape[1]} joints; {name} has {m.dof}")
        approach = float(np.max(np.abs(positions[0] - q_now)
                                / (m.velocity_limits * limits.velocity_scale * 0.5)))
        plan = approach + 0.5 + float(times[-1])
        motion = entry.layer.begin(plan, name=label, client_heartbeat=hold_to_run)
        entry.motion_owner = token_id
        entry.threads.append(self._spawn(entry, self._run_motion, motion, times, positions,
                                         approach + 0.5))
        return self.status(name)

    def _run_motion(self, entry: Connected, motion: Any, times: np.ndarray,
                    positions: np.ndarray, approach_s: float) -> None:
        dt = entry.robot.config.control_period
        start = time.monotonic()
        try:
            with motion:
                k = 0
                while True:
                    t = k * dt
                    target = positions[0] if t < approach_s else sample(
                        times, positions, t - approach_s)
                    entry.layer.send(target)
                    if t - approach_s > times[-1]:
                        break
                    k += 1
                    time.sleep(max(0.0, start + k * dt - time.monotonic()))
        except (MotionAbortedError, RobotConnectionError) as exc:
            motion.reason = motion.reason or str(exc)
        entry.last_motion = {"name": motion.name, "state": motion.state,
                             "reason": motion.reason}

    # -- stop everything ----------------------------------------------------------------
    def stop_all(self, emergency: bool = False) -> list[str]:
        stopped = []
        for name, entry in list(self.drivers.items()):
            if emergency:
                entry.layer.estop("e-stop from the STOP button")
            else:
                entry.layer.stop("stopped from the STOP button")
            stopped.append(name)
        return stopped

    def reset_estop(self, name: str) -> dict[str, Any]:
        self._get(name).layer.reset_estop()
        return self.status(name)

    def close(self) -> None:
        for name in list(self.drivers):
            self.disconnect(name)
