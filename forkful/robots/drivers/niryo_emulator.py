"""An emulator of the custom Niryo One firmware (thesis appendix A.4), on a serial line.

It reads commands from a file descriptor (the far end of a pseudo-terminal, so the
driver opens a real tty) and behaves as the appendix describes. For each MOVE it
plans every joint to arrive after 150 ms. Each joint's speed is capped by its
maximum, and speed changes by its maximum acceleration (it brakes in time), so some
joints arrive later than others. It keeps an estimate of the joints, reports it on STATE, and
holds on STOP. Servo commands closer than 10 ms to the previous one are queued, not
dropped, as the firmware queues them.

    python -m forkful.robots.drivers.niryo_emulator      # prints the tty to connect to
"""

from __future__ import annotations

import contextlib
import os
import select
import threading
import time
import tty
from dataclasses import dataclass

import numpy as np

from forkful.robots.drivers import niryo_protocol as proto

ARRIVE_S = 0.150  # [s] a MOVE's joints arrive this long after it (speed caps allowing)
SERVO_SPACING_S = 0.010  # [s] the firmware's gap between two servo commands


@dataclass
class EmulatorLimits:
    max_speed: np.ndarray  # [rad/s] per joint
    max_accel: np.ndarray  # [rad/s²] per joint


class NiryoFirmwareEmulator:
    """The firmware on the far end of a pty; ``tty_path`` is what the driver opens."""

    def __init__(self, dof: int = 6, limits: EmulatorLimits | None = None,
                 q0: np.ndarray | None = None, rate_hz: float = 1000.0,
                 link: str | None = None) -> None:
        """``link``: a path kept pointing at the current tty (so a replug keeps it)."""
        self.dof, self.rate_hz = dof, rate_hz
        self.limits = limits or EmulatorLimits(np.full(dof, 2.0), np.full(dof, 8.0))
        self.q = np.zeros(dof) if q0 is None else np.asarray(q0, dtype=float).copy()
        self.v = np.zeros(dof)
        self.target = self.q.copy()
        self.speed = np.zeros(dof)  # [rad/s] the cruise speed of the current move
        self.moves: list[tuple[float, np.ndarray]] = []  # (time received, target) log
        self.stops = 0
        self.bytes_in = 0
        self.lock = threading.Lock()
        self._link = link
        self._buffer = b""
        self._queue: list[np.ndarray] = []  # servo commands waiting for their 10 ms slot
        self._last_servo = -1.0
        self.master = self._slave = -1
        self._open_line()
        self._running = threading.Event()
        self._thread: threading.Thread | None = None

    def _open_line(self) -> None:
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)
        path = os.ttyname(self._slave)
        if self._link is None:
            self.tty_path = path
            return
        tmp = f"{self._link}.new"  # re-point the link atomically, as udev would
        if os.path.lexists(tmp):
            os.remove(tmp)
        os.symlink(path, tmp)
        os.replace(tmp, self._link)
        self.tty_path = self._link

    def start(self) -> NiryoFirmwareEmulator:
        self._running.set()
        self._thread = threading.Thread(target=self._loop, daemon=True,
                                        name="niryo-emulator")
        self._thread.start()
        return self

    def _close_line(self) -> None:
        for fd in (self.master, self._slave):
            if fd >= 0:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self.master = self._slave = -1

    def close(self) -> None:
        self._running.clear()
        if self._thread is not None:
            self._thread.join(timeout=2)
        self._close_line()

    def unplug(self) -> None:
        """A dropped USB port: the line goes away; the motors keep their state."""
        with self.lock:
            self._close_line()
            self._buffer = b""

    def replug(self) -> None:
        """The port comes back (a new tty behind the same ``tty_path`` link)."""
        with self.lock:
            self._open_line()

    # -- the firmware ---------------------------------------------------------------
    def _handle(self, now: float) -> None:
        while self._buffer:
            try:
                length = proto.message_length(self._buffer[0], self.dof)
            except proto.ProtocolError:
                self._buffer = self._buffer[1:]  # resynchronise on the next byte
                continue
            if len(self._buffer) < length:
                return
            message, self._buffer = self._buffer[:length], self._buffer[length:]
            command = message[0]
            with self.lock:
                if command == proto.MOVE:
                    self._queue.append(proto.decode_angles(message[1:], self.dof))
                elif command == proto.STATE:
                    os.write(self.master, proto.state_reply(self.q))
                elif command == proto.STOP:
                    self._queue.clear()
                    self.target, self.speed, self.v = self.q.copy(), np.zeros(self.dof), \
                        np.zeros(self.dof)
                    self.stops += 1

    def _move(self, target: np.ndarray, now: float) -> None:
        self.moves.append((now, target))
        self.target = target
        self.speed = np.minimum(np.abs(target - self.q) / ARRIVE_S, self.limits.max_speed)

    def _step(self, dt: float) -> None:
        with self.lock:
            error = self.target - self.q
            a = self.limits.max_accel
            # cruise at the planned speed, brake in time to stop on the target
            # the fastest speed from which braking at a per step still stops in time
            brake = a * dt * (np.sqrt(0.25 + 2 * np.abs(error) / (a * dt * dt)) - 0.5)
            wanted = np.sign(error) * np.minimum(self.speed, brake)
            before = self.v
            self.v = self.v + np.clip(wanted - self.v, -a * dt, a * dt)
            step = self.v * dt
            overshoot = np.abs(step) > np.abs(error)
            step[overshoot] = error[overshoot]
            # the speed really used (<= before), within the acceleration cap
            used = np.clip(error / dt, before - a * dt, before + a * dt)
            self.v[overshoot] = used[overshoot]
            self.q = self.q + step

    def _loop(self) -> None:
        period = 1.0 / self.rate_hz
        last = time.perf_counter()
        while self._running.is_set():
            master = self.master
            try:
                if master < 0:
                    raise OSError("unplugged")
                ready, _, _ = select.select([master], [], [], period)
                if ready:
                    data = os.read(master, 4096)
                    self.bytes_in += len(data)
                    self._buffer += data
                    self._handle(time.perf_counter())
            except (OSError, ValueError):
                time.sleep(period)  # the line is down: the motors keep their state
            now = time.perf_counter()
            with self.lock:
                if self._queue and now - self._last_servo >= SERVO_SPACING_S:
                    self._move(self._queue.pop(0), now)
                    self._last_servo = now
            self._step(now - last)
            last = now

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        with self.lock:
            return self.q.copy(), self.v.copy()


def main() -> int:
    emulator = NiryoFirmwareEmulator().start()
    print(emulator.tty_path, flush=True)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        emulator.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
