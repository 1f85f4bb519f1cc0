"""Run the real ``forkful serve`` (uvicorn on loopback) in a subprocess, as a user would."""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import httpx

FORKFUL = Path(sys.executable).with_name("forkful")


def run_cli(*args: str, cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    """``forkful ARGS...``, the installed console script, as a user runs it."""
    cmd = [str(FORKFUL)] if FORKFUL.is_file() else [sys.executable, "-m", "forkful"]
    return subprocess.run([*cmd, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class LiveServer:
    """One ``forkful serve`` process over a data dir; restartable, killable."""

    def __init__(self, data_dir: Path, env: dict[str, str] | None = None,
                 database_url: str | None = None, studio: bool = False,
                 args: list[str] | None = None) -> None:
        self.data_dir = data_dir
        self.env = {**os.environ, **(env or {})}
        self.database_url = database_url
        self.port = free_port()
        self.base_url = f"http://127.0.0.1:{self.port}"
        self.studio_port = free_port() if studio else 0
        self.studio_url = f"{self.base_url}/studio/" if studio else None
        self.proc: subprocess.Popen[bytes] | None = None
        self.admin_token: str | None = None
        self.log = data_dir / "server.log"
        self.args = args or []

    def start(self, timeout: float = 60.0) -> LiveServer:
        cmd = [str(FORKFUL) if FORKFUL.is_file() else "forkful", "serve", "--data-dir",
               str(self.data_dir), "--port", str(self.port), "--log-level", "warning",
               "--viser-port", str(self.studio_port)]
        if self.database_url:
            cmd += ["--database-url", self.database_url]
        cmd += self.args
        self.data_dir.mkdir(parents=True, exist_ok=True)
        with self.log.open("ab") as log:
            self.proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=self.env)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"forkful serve exited:\n{self.log.read_text()}")
            try:
                if httpx.get(f"{self.base_url}/api/health", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            time.sleep(0.1)
        else:
            raise RuntimeError(f"forkful serve did not come up:\n{self.log.read_text()}")
        tokens = re.findall(r"^\s+(fk_[A-Za-z0-9_-]+)\s*$", self.log.read_text(), re.M)
        if tokens and self.admin_token is None:
            self.admin_token = tokens[0]
        return self

    def kill9(self) -> None:
        assert self.proc is not None
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(10)

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.kill9()

    def client(self, token: str | None = None) -> httpx.Client:
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        return httpx.Client(base_url=self.base_url, headers=headers, timeout=30)

    def admin(self) -> httpx.Client:
        return self.client(self.admin_token)


class LiveCommand:
    """One long-running ``forkful ARGS...`` (``worker``, ``studio``), up once its log
    shows ``ready``."""

    def __init__(self, args: list[str], log: Path, ready: str,
                 env: dict[str, str] | None = None) -> None:
        self.args, self.log, self.ready = args, log, ready
        self.env = {**os.environ, **(env or {})}
        self.proc: subprocess.Popen[bytes] | None = None

    def start(self, timeout: float = 60.0) -> LiveCommand:
        cmd = [str(FORKFUL) if FORKFUL.is_file() else "forkful", *self.args]
        with self.log.open("ab") as log:
            self.proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=self.env)
        deadline = time.monotonic() + timeout
        while self.ready not in self.log.read_text(errors="replace"):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"forkful {self.args[0]} did not start:\n"
                                   f"{self.log.read_text()}")
            time.sleep(0.1)
        return self

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(10)


def live_worker(database_url: str, log: Path) -> LiveCommand:
    """``forkful worker`` over a PostgreSQL store (not started)."""
    return LiveCommand(["worker", "--database-url", database_url], log, "forkful worker")


def poll_json(client: httpx.Client, path: str, until: Callable[[Any], bool],
              limit_s: float = 60.0, every_s: float = 0.05) -> Any:
    """GET ``path`` until ``until(body)`` holds or ``limit_s`` passes; the last body.

    For state the server changes in the background (safety checks, feeding, motions);
    the caller asserts on what comes back."""
    deadline = time.monotonic() + limit_s
    while True:
        body = client.get(path).json()
        if until(body) or time.monotonic() > deadline:
            return body
        time.sleep(every_s)


def listen_events(server: LiveServer, path: str, until: Callable[[str, dict], bool],
                  timeout: float = 60) -> tuple[list[tuple[str, dict]], threading.Event,
                                                 threading.Thread]:
    """Read the SSE stream ``path`` in a thread until ``until(kind, data)``: the events so
    far, an event set at the first one, and the thread."""
    events: list[tuple[str, dict]] = []
    ready = threading.Event()

    def listen() -> None:
        kind = ""
        with server.client().stream("GET", path, timeout=timeout) as r:
            for line in r.iter_lines():
                if line.startswith("event:"):
                    kind = line.split(":", 1)[1].strip()
                elif line.startswith("data:"):
                    events.append((kind, json.loads(line[5:])))
                    ready.set()
                    if until(*events[-1]):
                        return

    thread = threading.Thread(target=listen, daemon=True)
    thread.start()
    return events, ready, thread


def ur5_wave_session(admin: httpx.Client, seconds: float, wait_for_check: bool) -> int:
    """A session on a slow UR5 base sweep (safe), optionally once its check is done."""
    import numpy as np

    t = np.arange(int(seconds * 20)) / 20.0
    q = np.tile([0.0, -1.57, 1.57, -1.57, -1.57, 0.0], (len(t), 1))
    q[:, 0] = 0.3 * np.sin(0.3 * t)
    demo = admin.post("/api/demonstrations", json={"robot": "ur5", "times": t.tolist(),
                                                   "positions": q.tolist()}).json()["id"]
    sid = admin.post("/api/sessions", json={"demonstration_id": demo}).json()["id"]
    if wait_for_check:
        state = poll_json(admin, f"/api/sessions/{sid}",
                          lambda s: s["current_proposal"]["safety"] != "checking")
        assert state["current_proposal"]["safety"] == "safe", state["current_proposal"]
    return sid


def label(client: httpx.Client, sid: int, n: int, body: dict[str, Any]) -> httpx.Response:
    """POST a label for proposal ``n`` once its simulation check is done (in the default
    ``auto`` mode the API refuses an answer while the check runs)."""
    poll_json(client, f"/api/sessions/{sid}/proposals/{n}",
              lambda p: p.get("safety") != "checking")
    return client.post(f"/api/sessions/{sid}/proposals/{n}/label", json=body)


def feeding_running(server: LiveServer) -> None:
    """Start a 3-bite feeding run as the admin and wait until it runs. It is live, paced
    to the wall clock, and runs for minutes: a STOP long after this finds it running."""
    admin = server.admin()
    assert admin.post("/api/feeding/start", json={"bites": 3}).status_code == 201
    assert poll_json(admin, "/api/feeding", lambda s: s["running"], 60)["running"]


def no_feeding_left(server: LiveServer) -> None:
    """Stop a feeding run that a test started and did not stop (it failed before its
    STOP): one left running would replay in every studio page of the next tests."""
    admin = server.admin()
    if admin.get("/api/feeding").json()["running"]:
        assert admin.post("/api/feeding/stop").status_code == 200
        poll_json(admin, "/api/feeding", lambda s: not s["running"], 60)


def family_peak_rss_mb(pid: int) -> float:
    """The largest peak resident memory [MB] of ``pid`` and its child processes."""
    peaks = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            if int(stat.parent.name) != pid and int(fields[1]) != pid:
                continue
            status = (stat.parent / "status").read_text()
        except (OSError, IndexError, ValueError):
            continue  # a process that ended meanwhile
        peaks += [int(line.split()[1]) / 1024 for line in status.splitlines()
                  if line.startswith("VmHWM:")]
    return max(peaks)


def end_cleanly_on_signals() -> None:
    """Make SIGTERM and SIGHUP raise SystemExit in the main thread, as Ctrl-C raises
    KeyboardInterrupt, so that every ``finally`` and context manager runs: a benchmark
    ended by a timeout's SIGTERM still stops the servers and the PostgreSQL it started."""
    import signal

    def leave(signum: int, _frame: object) -> None:
        raise SystemExit(128 + signum)

    for signum in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(signum, leave)
