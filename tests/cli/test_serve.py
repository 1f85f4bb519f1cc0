"""``forkful serve`` as a person starts it: what the first start prints, and a taken port."""

from __future__ import annotations

import re
import socket
from pathlib import Path

import pytest
from server_process import LiveServer, label
from server_process import run_cli as _run


@pytest.mark.parametrize("option", ["--port", "--viser-port"])
def test_serve_with_its_port_taken_creates_and_prints_nothing(tmp_path: Path,
                                                              option: str) -> None:
    """Issue 32, point 3: a taken port is refused before a store, a URL or a token."""
    with socket.socket() as holder:
        holder.bind(("127.0.0.1", 0))
        holder.listen()
        taken = holder.getsockname()[1]
        with socket.socket() as spare:  # a free port for the other option
            spare.bind(("127.0.0.1", 0))
            free = spare.getsockname()[1]
        ports = {"--port": free, "--viser-port": free}
        ports[option] = taken
        data = tmp_path / "data"
        out = _run("serve", "--data-dir", str(data), "--port", str(ports["--port"]),
                   "--viser-port", str(ports["--viser-port"]), cwd=tmp_path)
    assert out.returncode == 2, (out.stdout, out.stderr)
    assert out.stdout == "", out.stdout  # no "serving at", no admin token
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and f"127.0.0.1:{taken} is taken" in lines[0], out.stderr
    assert option in lines[0]
    assert not data.exists()  # no store was created


def test_the_first_start_prints_a_link_that_labels_the_sample_session(
        fresh_server: LiveServer) -> None:
    """Issue 32, point 2: the session URL printed at first start is a share link, and a
    tablet that opens it may label the sample session (and only that one)."""
    fresh_server.start()
    printed = fresh_server.log.read_text()
    links = re.findall(r"^\s+(http://\S+/\?session=(\d+)#token=(fk_[A-Za-z0-9_-]+))\s*$",
                       printed, re.M)
    assert len(links) == 1, printed
    _url, sid, token = links[0]
    session = fresh_server.client().get(f"/api/sessions/{sid}").json()
    n = session["current_proposal"]["n"]
    answered = label(fresh_server.client(token), int(sid), n, {"success": True})
    assert answered.status_code == 200, answered.text
    other = fresh_server.admin().post("/api/sessions", json={
        "demonstration_id": session["demonstration_id"]})
    assert other.status_code == 201, other.text
    refused = fresh_server.client(token).post(
        f"/api/sessions/{other.json()['id']}/proposals/0/label", json={"success": True})
    assert refused.status_code == 403, refused.text
    fresh_server.stop()
    fresh_server.start()  # a later start prints no new link
    assert len(re.findall(r"#token=", fresh_server.log.read_text())) == 1
