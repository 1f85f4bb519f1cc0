"""The byte protocol of the custom Niryo One firmware (thesis appendix A.4).

A command is one "command id" byte, then its parameters. The thesis firmware knows one
command, MOVE: 2 bytes per joint, high byte first. Each pair maps 0..65535 linearly
onto [-2π, 2π] rad. The command id leaves room for more, and Forkful's firmware
emulator (and driver) add two:

| id | name | parameters | reply |
|---|---|---|---|
| 0x01 | MOVE | 2 bytes per joint | none |
| 0x02 | STATE | none | 0x82, then 2 bytes per joint (the firmware's estimate) |
| 0x03 | STOP | none | none: the joints hold where they are now |

One step of the encoding is 4π / 65535 ≈ 1.9e-4 rad, so a round trip is off by at
most half of that.
"""

from __future__ import annotations

import numpy as np

from forkful.errors import ForkfulError

MOVE, STATE, STOP = 0x01, 0x02, 0x03
STATE_REPLY = 0x80 | STATE
LOW, HIGH = -2 * np.pi, 2 * np.pi  # [rad] the range the two bytes span
STEP = (HIGH - LOW) / 65535  # [rad] one count


class ProtocolError(ForkfulError):
    """Bytes that are not a valid firmware message."""


def encode_angles(q: np.ndarray) -> bytes:
    """Joint angles [rad] as 2 bytes each, high byte first (clipped to [-2π, 2π])."""
    q = np.asarray(q, dtype=float)
    if not np.all(np.isfinite(q)):
        raise ProtocolError(f"joint angles must be finite, got {q.tolist()}")
    counts = np.rint((np.clip(q, LOW, HIGH) - LOW) / STEP).astype(">u2")
    return counts.tobytes()


def decode_angles(data: bytes, dof: int) -> np.ndarray:
    """Inverse of :func:`encode_angles` [rad]."""
    if len(data) != 2 * dof:
        raise ProtocolError(f"{dof} joints need {2 * dof} bytes, got {len(data)}")
    return LOW + np.frombuffer(data, dtype=">u2").astype(float) * STEP


def move_command(q: np.ndarray) -> bytes:
    return bytes([MOVE]) + encode_angles(q)


def state_reply(q: np.ndarray) -> bytes:
    return bytes([STATE_REPLY]) + encode_angles(q)


def message_length(command: int, dof: int) -> int:
    """Bytes in a whole message that starts with ``command``."""
    if command == MOVE:
        return 1 + 2 * dof
    if command in (STATE, STOP):
        return 1
    if command == STATE_REPLY:
        return 1 + 2 * dof
    raise ProtocolError(f"unknown command id 0x{command:02x}; known: MOVE 0x01, "
                        "STATE 0x02, STOP 0x03 (and the STATE reply 0x82)")
