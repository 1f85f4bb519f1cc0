"""Replay a recorded utensil pose trajectory through the pose tracker (thesis §3.1.3).

The recording's motion is replayed relative to where it starts. Its first pose is
pinned to ``anchor`` (by default, where the tool is when the replay starts), moved by
``offset`` [m] (where to scoop), and slowed by ``slowdown`` (5× by default, as the
thesis replayed the human fork trajectory). Each position is the recording's
displacement from its start, added to the anchor. Each orientation is the
recording's rotation since its start, applied to the tool's starting orientation
in the base frame. So the human's wrist turns are reproduced, whatever frame the
fork sensor used.

``load_human_fork(path)`` reads the instrumented-fork CSV of Bhattacharjee et al.
(``Time(s)``, ``P_x(m)``…, ``O_x(rad)``… columns). The orientation columns are taken
as extrinsic x-y-z Euler angles. The dataset does not say which convention it uses,
and only rotations relative to the first sample matter here.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from forkful.errors import ForkfulError
from forkful.robots.control.pose_tracker import PoseTracker, TrackerStep

DEFAULT_SLOWDOWN = 5.0


@dataclass(frozen=True)
class PoseRecording:
    """Timed utensil poses: times (n,) [s], positions (n, 3) [m], rotations."""

    times: np.ndarray
    positions: np.ndarray
    rotations: Rotation
    name: str = ""

    @property
    def duration(self) -> float:
        return float(self.times[-1] - self.times[0])


def load_human_fork(path: str | Path, start: float = 0.0, end: float | None = None
                    ) -> PoseRecording:
    """The fork tip's poses from a food-manipulation dataset CSV, optionally cut [s]."""
    path = Path(path)
    with path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        raise ForkfulError(f"{path}: empty file")
    head = [h.strip() for h in rows[0]]
    need = ["Time(s)", "P_x(m)", "P_y(m)", "P_z(m)", "O_x(rad)", "O_y(rad)", "O_z(rad)"]
    missing = [n for n in need if n not in head]
    if missing:
        raise ForkfulError(f"{path}: missing columns {missing}; the file has {head}")
    cols = [head.index(n) for n in need]
    try:
        data = np.array([[float(r[c]) for c in cols] for r in rows[1:] if r], dtype=float)
    except (ValueError, IndexError) as exc:
        raise ForkfulError(f"{path}: a row is not numeric: {exc}") from None
    t = data[:, 0] - data[0, 0]
    keep = (t >= start) & (t <= (np.inf if end is None else end))
    if keep.sum() < 2:
        raise ForkfulError(f"{path}: fewer than 2 samples in [{start}, {end}] s")
    data, t = data[keep], t[keep] - t[keep][0]
    return PoseRecording(t, data[:, 1:4], Rotation.from_euler("xyz", data[:, 4:7]),
                         name=path.stem)


class TrajectoryPlayer:
    """Turns a recording into tracker targets over replay time, and runs them."""

    def __init__(self, recording: PoseRecording, anchor: np.ndarray,
                 offset: np.ndarray | None = None, slowdown: float = DEFAULT_SLOWDOWN) -> None:
        """``anchor``: ``T_base_tool`` (4x4) the recording's first pose is pinned to."""
        if slowdown <= 0:
            raise ForkfulError(f"slowdown must be > 0, got {slowdown}")
        self.recording, self.slowdown = recording, float(slowdown)
        self.anchor = np.asarray(anchor, dtype=float)
        self.offset = np.zeros(3) if offset is None else np.asarray(offset, dtype=float)
        self._slerp = Slerp(recording.times, recording.rotations)
        self._r0_inv = recording.rotations[0].inv()

    @property
    def duration(self) -> float:
        """The replay's duration [s] (the recording's, times the slowdown)."""
        return self.recording.duration * self.slowdown

    def target(self, t: float) -> np.ndarray:
        """``T_base_tool`` target at replay time ``t`` [s]."""
        rec = self.recording
        s = float(np.clip(t / self.slowdown, rec.times[0], rec.times[-1]))
        p = np.array([np.interp(s, rec.times, rec.positions[:, k]) for k in range(3)])
        relative = self._slerp([s])[0] * self._r0_inv  # rotation since the start (world)
        T = np.eye(4)
        T[:3, :3] = relative.as_matrix() @ self.anchor[:3, :3]
        T[:3, 3] = self.anchor[:3, 3] + self.offset + (p - rec.positions[0])
        return T

    def run(self, tracker: PoseTracker, q0: np.ndarray, rate_hz: float = 100.0,
            settle_cycles: int = 200) -> tuple[np.ndarray, np.ndarray, list[TrackerStep]]:
        """Track the whole replay at ``rate_hz`` [Hz]: times [s], joints (n, dof) [rad], steps.

        One tracker cycle per control period; a few more cycles at the end let the
        tool settle on the last pose.
        """
        n = int(np.floor(self.duration * rate_hz)) + 1
        times = np.arange(n + settle_cycles) / rate_hz
        q = np.asarray(q0, dtype=float)
        joints, steps = [], []
        for t in times:
            step = tracker.step(q, self.target(float(t)))
            q = step.q
            joints.append(q)
            steps.append(step)
            if t > self.duration and step.status != "moving":
                break
        return times[:len(joints)], np.array(joints), steps
