"""Any ROS arm through rosbridge, with ``roslibpy`` (``pip install 'forkful[ros]'``).

This is how Forkful drives the Kinova MICO through kinova-ros, or any arm with a joint
trajectory controller:
- ``read_state`` is the newest ``sensor_msgs/JointState`` on ``joint_states_topic``,
  reordered into the model's joints (``ros_joint_names`` maps them).
- ``send`` publishes a one-point ``trajectory_msgs/JointTrajectory`` goal on
  ``trajectory_topic``, due one control period later.
- ``stop`` publishes an empty trajectory, which makes ROS trajectory controllers hold.
- ``set_teach_mode`` calls a ``std_srvs/SetBool`` service (``teach_service``), such
  as a driver's admittance or free-drive switch, when one is configured.

Tested against a small rosbridge-protocol WebSocket peer in the test suite.
"""

from __future__ import annotations

import contextlib
import threading
import time
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from forkful.robots.drivers.extras import require
from forkful.robots.robot import (
    Capabilities,
    Robot,
    RobotConfig,
    RobotConnectionError,
    RobotState,
    register,
)


@dataclass
class RosBridgeConfig(RobotConfig):
    type: ClassVar[str] = "ros_bridge"
    model: str = "kinova_mico"
    host: str = "localhost"
    port: int = 9090
    joint_states_topic: str = "/joint_states"
    trajectory_topic: str = "/arm_controller/command"
    ros_joint_names: list[str] | None = None  # the ROS names, in the model's joint order
    teach_service: str = ""  # a std_srvs/SetBool service; "" = no teach mode
    control_period: float = 0.05  # [s]
    timeout: float = 5.0  # [s] to connect, and to wait for the first joint state


@register
class RosBridgeRobot(Robot):
    config_class = RosBridgeConfig
    config: RosBridgeConfig

    def __init__(self, config: RosBridgeConfig) -> None:
        super().__init__(config)
        self.names = list(config.ros_joint_names or self.model.joint_names)
        if len(self.names) != self.model.dof:
            raise RobotConnectionError(f"ros_joint_names needs {self.model.dof} names for "
                                       f"{self.model.name}, got {len(self.names)}")
        self.ros: Any = None
        self._states: Any = None
        self._goals: Any = None
        self._latest: tuple[float, np.ndarray, np.ndarray] | None = None
        self._fresh = threading.Event()
        self.teach_mode = False

    @property
    def capabilities(self) -> Capabilities:
        return Capabilities(velocities=True, timestamps=True,
                            teach_mode=bool(self.config.teach_service),
                            streaming_hz=1.0 / self.config.control_period)

    @property
    def is_connected(self) -> bool:
        return self.ros is not None and self.ros.is_connected

    def connect(self) -> None:
        if self.is_connected:
            return
        roslibpy = require("roslibpy", "ros")
        c = self.config
        ros = roslibpy.Ros(host=c.host, port=c.port)
        try:
            ros.run(timeout=c.timeout)
        except Exception as exc:  # roslibpy raises its own and twisted's errors
            raise RobotConnectionError(f"cannot reach rosbridge at ws://{c.host}:{c.port}: "
                                       f"{exc}") from None
        self.ros = ros
        self._states = roslibpy.Topic(ros, c.joint_states_topic, "sensor_msgs/JointState")
        self._states.subscribe(self._on_joint_state)
        self._goals = roslibpy.Topic(ros, c.trajectory_topic, "trajectory_msgs/JointTrajectory")
        self._goals.advertise()

    def disconnect(self) -> None:
        if self.ros is not None:
            for topic, leave in ((self._states, "unsubscribe"), (self._goals, "unadvertise")):
                with contextlib.suppress(Exception):
                    getattr(topic, leave)()
            self.ros.close()
        self.ros = None

    def _on_joint_state(self, message: dict[str, Any]) -> None:
        index = {name: i for i, name in enumerate(message.get("name", []))}
        if not all(n in index for n in self.names):
            return  # another arm's joints (e.g. the gripper alone)
        pos, vel = message.get("position", []), message.get("velocity", [])
        q = np.array([pos[index[n]] for n in self.names], dtype=float)
        dq = (np.array([vel[index[n]] for n in self.names], dtype=float)
              if len(vel) == len(pos) else np.full(len(self.names), np.nan))
        stamp = message.get("header", {}).get("stamp", {})
        t = float(stamp.get("secs", 0)) + 1e-9 * float(stamp.get("nsecs", 0)) or time.time()
        self._latest = (t, q, dq)
        self._fresh.set()

    def read_state(self) -> RobotState:
        self._require_connection()
        if not self._fresh.wait(self.config.timeout) or self._latest is None:
            raise RobotConnectionError(f"no {self.config.joint_states_topic} message with "
                                       f"joints {self.names} within {self.config.timeout:g} s")
        t, q, dq = self._latest
        return RobotState(t, q, dq, self.teach_mode)

    def _trajectory(self, points: list[tuple[float, np.ndarray]]) -> dict[str, Any]:
        return {"header": {"stamp": {"secs": 0, "nsecs": 0}, "frame_id": ""},
                "joint_names": self.names,
                "points": [{"positions": [float(v) for v in q], "velocities": [],
                            "accelerations": [], "effort": [],
                            "time_from_start": {"secs": int(t), "nsecs": int((t % 1) * 1e9)}}
                           for t, q in points]}

    def _command(self, q: np.ndarray) -> None:
        roslibpy = require("roslibpy", "ros")
        self._goals.publish(roslibpy.Message(self._trajectory([(self.config.control_period,
                                                                q)])))

    def stop(self) -> None:
        self._require_connection()
        roslibpy = require("roslibpy", "ros")
        self._goals.publish(roslibpy.Message(self._trajectory([])))  # empty: hold
        self._last_sent = None

    def set_teach_mode(self, enabled: bool) -> None:
        self._require_connection()
        if not self.config.teach_service:
            raise RobotConnectionError("no teach_service configured: this ROS arm has no "
                                       "free-drive switch Forkful knows of")
        roslibpy = require("roslibpy", "ros")
        service = roslibpy.Service(self.ros, self.config.teach_service, "std_srvs/SetBool")
        reply = service.call(roslibpy.ServiceRequest({"data": enabled}),
                             timeout=self.config.timeout)
        if not reply.get("success", False):
            raise RobotConnectionError(f"{self.config.teach_service} refused: "
                                       f"{reply.get('message', '')}")
        self.teach_mode = enabled
        self._last_sent = None
