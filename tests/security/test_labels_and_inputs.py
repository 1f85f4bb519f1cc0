"""Findings 4, 6 and 9: no label while the simulation check runs (auto mode), bad input
is a clear 4xx and never a 500, and only serial devices open as serial ports."""

from __future__ import annotations

import json
import os
import signal
import subprocess
from pathlib import Path

import numpy as np
from server_process import LiveServer, label, poll_json


def _workers(pid: int) -> list[int]:
    """The server's spawned worker processes (not multiprocessing's resource tracker)."""
    out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout
    kids = [int(p) for p in out.split()]
    return [k for k in kids if "resource_tracker" not in
            Path(f"/proc/{k}/cmdline").read_bytes().decode(errors="replace")]


def test_a_label_during_the_check_is_refused_with_409(tmp_path: Path) -> None:
    live = LiveServer(tmp_path / "data").start()
    try:
        admin = live.admin()
        seeded = admin.get("/api/sessions").json()[-1]
        poll_json(admin, f"/api/sessions/{seeded['id']}",
                  lambda s: s["current_proposal"]["safety"] != "checking")
        workers = _workers(live.proc.pid)  # type: ignore[union-attr]
        assert workers, "the safety worker should be running after the first check"
        for w in workers:  # hold the check back: the next proposal stays "checking"
            os.kill(w, signal.SIGSTOP)
        try:
            sid = admin.post("/api/sessions", json={
                "demonstration_id": seeded["demonstration_id"]}).json()["id"]
            r = admin.post(f"/api/sessions/{sid}/proposals/0/label", json={"success": True})
            assert r.status_code == 409, r.text
            assert "still being checked in simulation" in r.json()["detail"]
            assert admin.get(f"/api/sessions/{sid}").json()["iteration"] == 0
        finally:
            for w in workers:
                os.kill(w, signal.SIGCONT)
        assert label(admin, sid, 0, {"success": True}).status_code == 200
    finally:
        live.stop()


def test_bad_input_gets_a_clear_4xx(server) -> None:
    admin = server.admin()
    deep = "[" * 100_000 + "]" * 100_000
    cases = [
        ("post", "/api/demonstrations", {"content": deep,
                                         "headers": {"content-type": "application/json"}}),
        ("post", "/api/demonstrations", {"files": {"file": ("deep.json", deep)},
                                         "data": {"format": "json", "robot": "ur5"}}),
        ("post", "/api/sessions", {"content": deep,
                                   "headers": {"content-type": "application/json"}}),
        ("post", "/api/sessions", {"json": {"demonstration_id": 1, "delta0": 1e308}}),
        ("post", "/api/sessions", {"json": {"demonstration_id": 1, "endpoint_weight": 1e300}}),
        ("post", "/api/sessions", {"json": {"demonstration_id": 1, "name": "a\x00b"}}),
        ("post", "/api/robots/ur5/connect", {"json": {"type": "sim",
                                                      "options": {"model": "kinova_mico"}}}),
        ("post", "/api/robots/ur5/connect", {"json": {"type": "sim",
                                                      "options": {"control_period": "abc"}}}),
        ("post", "/api/robots/ur5/connect", {"json": {"type": "sim",
                                                      "options": {"control_period": 0}}}),
        ("post", "/api/robots/ur5/connect", {"json": {"type": "sim",
                                                      "options": {"time_step": 1e300}}}),
    ]
    t = np.arange(10) * 0.1
    huge = np.zeros((10, 6))
    huge[3, 2] = 1e300
    text = "\n".join(",".join(str(v) for v in [ti, *row]) for ti, row in zip(t, huge, strict=True))
    cases.append(("post", "/api/demonstrations", {"files": {"file": ("huge.csv", text)},
                                                  "data": {"format": "csv", "robot": "ur5"}}))
    cases.append(("post", "/api/demonstrations", {"json": {
        "robot": "ur5", "times": t.tolist(), "positions": huge.tolist(), "name": "x"}}))
    for method, path, kwargs in cases:
        r = getattr(admin, method)(path, **kwargs)
        shown = json.dumps(kwargs.get("json"))[:80] if "json" in kwargs else path
        assert 400 <= r.status_code < 500, (path, shown, r.status_code, r.text[:300])
        assert r.json()["detail"], (path, r.text)
    assert admin.get("/api/robots/ur5").json()["driver"] is None  # nothing was connected


def test_only_serial_devices_open_as_serial_ports(server, tmp_path: Path) -> None:
    admin = server.admin()
    plain = tmp_path / "ttyUSB0"
    plain.write_text("not a device")
    for port in ("/etc/passwd", "/dev/null", "/dev/tty", str(plain)):
        r = admin.post("/api/robots/niryo_one/connect",
                       json={"type": "niryo_serial", "options": {"port": port}})
        assert r.status_code == 422, (port, r.text)
        assert "is not a serial device" in r.json()["detail"]
    assert admin.get("/api/robots/niryo_one").json()["driver"] is None
