"""A small rosbridge v2 peer for tests: a ROS arm behind a WebSocket, no ROS needed.

It answers ``subscribe``, ``advertise``, ``publish`` and ``call_service`` as
rosbridge_server does. It publishes ``sensor_msgs/JointState`` at 50 Hz, and moves
its joints to the last point of every ``trajectory_msgs/JointTrajectory`` it is
sent, over that point's ``time_from_start``. An empty trajectory holds the joints.
Every message it received is kept in ``received``.
"""

from __future__ import annotations

import asyncio
import json
import threading
import time
from typing import Any

import numpy as np
import websockets
from server_process import free_port


class RosbridgePeer:
    def __init__(self, joint_names: list[str], trajectory_topic: str = "/arm_controller/command",
                 teach_service: str = "/arm/free_drive") -> None:
        self.names, self.trajectory_topic, self.teach_service = joint_names, trajectory_topic, \
            teach_service
        self.q = np.zeros(len(joint_names))
        self._from = self.q.copy()
        self._to = self.q.copy()
        self._t0, self._t1 = 0.0, 0.0
        self.received: list[dict[str, Any]] = []
        self.trajectories: list[dict[str, Any]] = []
        self.free_drive = False
        self.port = free_port()
        self._loop = asyncio.new_event_loop()
        self._subscribers: set[Any] = set()
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def start(self) -> RosbridgePeer:
        self._thread.start()
        assert self._ready.wait(5)
        return self

    def stop(self) -> None:
        self._loop.call_soon_threadsafe(self._stop_event.set)
        self._thread.join(timeout=5)

    def _joints_now(self) -> np.ndarray:
        now = time.monotonic()
        if now >= self._t1:
            return self._to.copy()
        s = (now - self._t0) / max(1e-9, self._t1 - self._t0)
        return self._from + s * (self._to - self._from)

    def _on_trajectory(self, msg: dict[str, Any]) -> None:
        self.trajectories.append(msg)
        self.q = self._joints_now()
        if not msg["points"]:  # empty: hold where you are
            self._from = self._to = self.q.copy()
            self._t0 = self._t1 = time.monotonic()
            return
        index = {n: i for i, n in enumerate(msg["joint_names"])}
        last = msg["points"][-1]
        d = last["time_from_start"]
        self._from = self.q.copy()
        self._to = np.array([last["positions"][index[n]] for n in self.names])
        self._t0 = time.monotonic()
        self._t1 = self._t0 + d["secs"] + 1e-9 * d["nsecs"]

    async def _client(self, ws: Any) -> None:
        async for raw in ws:
            msg = json.loads(raw)
            self.received.append(msg)
            op = msg.get("op")
            if op == "subscribe" and msg["topic"] == "/joint_states":
                self._subscribers.add(ws)
            elif op == "publish" and msg["topic"] == self.trajectory_topic:
                self._on_trajectory(msg["msg"])
            elif op == "call_service":
                ok = msg["service"] == self.teach_service
                if ok:
                    self.free_drive = bool(msg.get("args", {}).get("data"))
                await ws.send(json.dumps({"op": "service_response", "id": msg.get("id"),
                                          "service": msg["service"], "result": True,
                                          "values": {"success": ok, "message": ""}}))
        self._subscribers.discard(ws)

    async def _publish_states(self) -> None:
        while True:
            q = self._joints_now()
            now = time.time()
            state = {"op": "publish", "topic": "/joint_states", "msg": {
                "header": {"stamp": {"secs": int(now), "nsecs": int((now % 1) * 1e9)},
                           "frame_id": ""},
                "name": [*self.names, "finger_1"], "position": [*q.tolist(), 0.0],
                "velocity": [0.0] * (len(self.names) + 1), "effort": []}}
            for ws in list(self._subscribers):
                try:
                    await ws.send(json.dumps(state))
                except websockets.ConnectionClosed:
                    self._subscribers.discard(ws)
            await asyncio.sleep(0.02)

    def _run(self) -> None:
        asyncio.set_event_loop(self._loop)

        async def main() -> None:
            self._stop_event = asyncio.Event()
            async with websockets.serve(self._client, "127.0.0.1", self.port):
                publisher = asyncio.create_task(self._publish_states())
                self._ready.set()
                await self._stop_event.wait()
                publisher.cancel()

        self._loop.run_until_complete(main())
