"""Findings 7 and 8: worker processes die with a killed server, and event streams are
capped per address and in total."""

from __future__ import annotations

import contextlib
import time
from pathlib import Path

import httpx
from server_process import LiveServer, poll_json

from forkful.processes import POLL_S


def _children(pid: int) -> list[int]:
    kids = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        kids += [int(c) for c in (task / "children").read_text().split()]
    return kids


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return False
    return state != "Z"


def test_workers_exit_when_the_server_is_killed(tmp_path: Path) -> None:
    live = LiveServer(tmp_path / "data").start()
    admin = live.admin()
    sid = admin.get("/api/sessions").json()[-1]["id"]
    poll_json(admin, f"/api/sessions/{sid}",
              lambda s: s["current_proposal"]["safety"] != "checking")
    workers = _children(live.proc.pid)  # type: ignore[union-attr]
    assert workers, "the safety check runs in a worker process"
    live.kill9()
    # The kernel signals them at once (PR_SET_PDEATHSIG); the watch thread is the backstop.
    deadline = time.monotonic() + 60 * POLL_S
    while any(_alive(w) for w in workers):
        assert time.monotonic() < deadline, [w for w in workers if _alive(w)]
        time.sleep(0.05)


def test_event_streams_are_capped(tmp_path: Path) -> None:
    live = LiveServer(tmp_path / "data", env={
        "FORKFUL_SSE_PER_ADDRESS": "2", "FORKFUL_SSE_TOTAL": "3",
        "FORKFUL_TRUSTED_PROXIES": '["127.0.0.1"]'}).start()
    try:
        sid = live.client().get("/api/sessions").json()[-1]["id"]
        url = f"{live.base_url}/api/sessions/{sid}/events"
        with contextlib.ExitStack() as stack:
            def open_stream(address: str) -> int:
                client = stack.enter_context(httpx.Client(timeout=10))
                r = stack.enter_context(client.stream(
                    "GET", url, headers={"X-Forwarded-For": address}))
                return r.status_code

            assert open_stream("203.0.113.1") == 200
            assert open_stream("203.0.113.1") == 200
            third = httpx.get(url, headers={"X-Forwarded-For": "203.0.113.1"}, timeout=10)
            assert third.status_code == 429 and third.headers["retry-after"]
            assert open_stream("203.0.113.2") == 200
            full = httpx.get(url, headers={"X-Forwarded-For": "203.0.113.3"}, timeout=10)
            assert full.status_code == 503 and "event streams are open" in full.json()["detail"]
        # Closed streams give their places back.
        def reopened() -> bool:
            with httpx.Client(timeout=10) as c, c.stream(
                    "GET", url, headers={"X-Forwarded-For": "203.0.113.3"}) as r:
                return r.status_code == 200
        deadline = time.monotonic() + 30
        while not reopened():
            assert time.monotonic() < deadline
            time.sleep(0.2)
    finally:
        live.stop()
