"""The Niryo One with the thesis's custom firmware, over a serial port (appendix A.4).

Commands go out through one writer thread. It sends the newest target at most once
every 10 ms, the firmware's servo spacing. A target replaced before its turn is never
sent, so ``send`` rate-limits itself. ``read_state`` asks the firmware for its joint
estimate (STATE) and times it.

A dropped port (an unplugged USB cable) is noticed on the next read or write. The
driver then forgets any command not yet written, because a target from before the
drop is stale once the arm is back. It reopens the port, asks for the state, and
sends only what is commanded after that. The firmware has no encoders and no
free-drive: teach mode is the motors' disable button, so ``set_teach_mode`` refuses
with that explanation.
"""

from __future__ import annotations

import contextlib
import os
import re
import stat
import termios
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from forkful.errors import ForkfulError
from forkful.robots.drivers import niryo_protocol as proto
from forkful.robots.drivers.extras import require
from forkful.robots.robot import (
    Capabilities,
    Robot,
    RobotConfig,
    RobotConnectionError,
    RobotState,
    register,
)

SERVO_SPACING_S = 0.010  # [s] the firmware drops servo commands closer than this


@dataclass
class NiryoSerialConfig(RobotConfig):
    type: ClassVar[str] = "niryo_serial"
    model: str = "niryo_one"
    port: str = "/dev/ttyACM0"
    baudrate: int = 115200
    control_period: float = 0.02  # [s]
    min_spacing: float = SERVO_SPACING_S  # [s] between two MOVE commands
    reply_timeout: float = 0.2  # [s] to wait for a STATE reply
    reconnect_timeout: float = 2.0  # [s] to wait for a dropped port to come back


#: What a serial port may be: a character device under /dev named like a serial line
#: (ttyS0, ttyUSB0, ttyACM0, ttyAMA0, a pseudo-terminal pts/N, rfcomm0, macOS cu.*),
#: after following links (/dev/serial/by-id/...). ``FORKFUL_SERIAL_PORTS`` (paths
#: separated by commas) allows others. An admin must not be able to make the server
#: open /etc/passwd, a console or /dev/mem as "a serial port".
SERIAL_NAME = re.compile(r"^(tty[A-Z][A-Za-z]*\d+|pts/\d+|rfcomm\d+|cu\.[\w.-]+)$")


def check_serial_port(port: str) -> None:
    """Raise :class:`ForkfulError` (a bad option, HTTP 422) unless ``port`` is a serial
    device."""
    allowed = {p.strip() for p in os.environ.get("FORKFUL_SERIAL_PORTS", "").split(",")
               if p.strip()}
    if port in allowed:
        return
    real = os.path.realpath(port)
    try:
        is_char = stat.S_ISCHR(os.stat(real).st_mode)
    except OSError:  # nothing there (unplugged): opening it fails with its own message
        return
    name = real[len("/dev/"):] if real.startswith("/dev/") else ""
    if not (SERIAL_NAME.match(name) and is_char):
        raise ForkfulError(
            f"{port!r} is not a serial device: give a port such as /dev/ttyACM0, "
            "/dev/ttyUSB0 or /dev/serial/by-id/..., or list it in FORKFUL_SERIAL_PORTS")


@register
class NiryoSerialRobot(Robot):
    config_class = NiryoSerialConfig
    config: NiryoSerialConfig

    def __init__(self, config: NiryoSerialConfig) -> None:
        super().__init__(config)
        self._serial = None
        self._io = threading.RLock()  # one talker on the line at a time
        self._pending: np.ndarray | None = None
        self._wake = threading.Condition()
        self._writer: threading.Thread | None = None
        self._closing = False
        self._connected = False
        self.last_write = 0.0
        self.move_times: deque[float] = deque(maxlen=1000)  # [s] monotonic, of each MOVE
        self.reconnects = 0

    @property
    def capabilities(self) -> Capabilities:
        return Capabilities(velocities=False, timestamps=True, teach_mode=False,
                            streaming_hz=1.0 / self.config.min_spacing)

    @property
    def is_connected(self) -> bool:
        return self._connected  # stays True while a dropped port is being reopened

    def _open(self) -> None:
        serial = require("serial", "niryo", "pyserial")
        try:
            self._serial = serial.Serial(self.config.port, self.config.baudrate,
                                         timeout=self.config.reply_timeout)
        except (OSError, serial.SerialException) as exc:
            raise RobotConnectionError(f"cannot open the Niryo One's port "
                                       f"{self.config.port}: {exc}") from None

    def connect(self) -> None:
        if self._connected:
            return
        check_serial_port(self.config.port)
        self._open()
        self._closing = False
        self._connected = True
        self._writer = threading.Thread(target=self._write_loop, daemon=True,
                                        name="niryo-writer")
        self._writer.start()

    def disconnect(self) -> None:
        self._closing = True
        self._connected = False
        with self._wake:
            self._wake.notify_all()
        if self._writer is not None:
            self._writer.join(timeout=1)
        with self._io:
            if self._serial is not None:
                self._serial.close()
            self._serial = None

    # -- the line ---------------------------------------------------------------------
    def _reconnect(self) -> None:
        """Reopen a dropped port; whatever was waiting to be sent is dropped (stale)."""
        with self._io:
            if self._serial is not None:
                with contextlib.suppress(OSError):
                    self._serial.close()
            self._serial = None
            deadline = time.monotonic() + self.config.reconnect_timeout
            while True:
                try:
                    self._open()
                    break
                except RobotConnectionError:
                    if time.monotonic() > deadline:
                        raise
                    time.sleep(0.05)
            with self._wake:
                self._pending = None  # commanded while the line was down: stale now
            self._last_sent = None  # limit the next command from the arm's real state
            self.reconnects += 1

    def _transact(self, message: bytes, reply: int = 0) -> bytes:
        """Write ``message``; read a ``reply``-byte answer. Reconnects once on a drop."""
        serial = require("serial", "niryo", "pyserial")
        for attempt in (0, 1):
            try:
                with self._io:
                    if self._serial is None:
                        raise serial.SerialException("port closed")
                    if reply:
                        self._serial.reset_input_buffer()
                    self._serial.write(message)
                    self._serial.flush()
                    self.last_write = time.monotonic()
                    if message[0] == proto.MOVE:
                        self.move_times.append(self.last_write)
                    return self._serial.read(reply) if reply else b""
            except (OSError, serial.SerialException, termios.error):
                if attempt or self._closing:
                    raise RobotConnectionError(f"the Niryo One's port {self.config.port} "
                                               "dropped and did not come back") from None
                self._reconnect()
                if message[0] == proto.MOVE:
                    return b""  # never resend a command from before the drop
        return b""

    def _write_loop(self) -> None:
        while not self._closing:
            with self._wake:
                while self._pending is None and not self._closing:
                    self._wake.wait(0.1)
                target, self._pending = self._pending, None
            if target is None:
                continue
            wait = self.config.min_spacing - (time.monotonic() - self.last_write)
            if wait > 0:
                time.sleep(wait)
            with self._wake:
                if self._pending is not None:  # a newer target came meanwhile: send that
                    target, self._pending = self._pending, None
            try:
                self._transact(proto.move_command(target))
            except RobotConnectionError:
                time.sleep(0.05)

    # -- the interface ----------------------------------------------------------------
    def read_state(self) -> RobotState:
        self._require_connection()
        dof = self.model.dof
        answer = self._transact(bytes([proto.STATE]), reply=1 + 2 * dof)
        if len(answer) != 1 + 2 * dof or answer[0] != proto.STATE_REPLY:
            raise RobotConnectionError(f"the Niryo One did not answer STATE within "
                                       f"{self.config.reply_timeout:g} s ({len(answer)} bytes)")
        q = proto.decode_angles(answer[1:], dof)
        return RobotState(time.monotonic(), q, np.full(dof, np.nan), False)

    def _command(self, q: np.ndarray) -> None:
        with self._wake:
            self._pending = np.asarray(q, dtype=float).copy()
            self._wake.notify()

    def stop(self) -> None:
        """Hold where the joints are now: STOP, ahead of anything queued."""
        self._require_connection()
        with self._wake:
            self._pending = None
        self._transact(bytes([proto.STOP]))
        self._last_sent = None

    def set_teach_mode(self, enabled: bool) -> None:
        if enabled:
            raise RobotConnectionError(
                "the custom Niryo firmware has no free-drive: press the stepper disable "
                "button to move the arm by hand, and re-initialise it at the start pose")
