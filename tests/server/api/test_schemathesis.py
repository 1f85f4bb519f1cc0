"""Property-based API testing against the live server's own OpenAPI document."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import httpx
import pytest
from server_process import LiveServer

SCHEMATHESIS = Path(sys.executable).with_name("schemathesis")
MUTATING = {"post", "put", "patch", "delete"}


def test_no_5xx_and_auth_is_enforced(tmp_path: Path) -> None:
    # Its own server, with the failed-auth limiter opened wide: the unauthenticated probes
    # would otherwise get every later request answered 429 and leave routes untested.
    from server_process import LiveServer

    server = LiveServer(tmp_path / "data", env={"FORKFUL_AUTH_FAILURES_PER_MINUTE": "1000000"})
    server.start()
    try:
        _fuzz(server)
    finally:
        server.stop()


def _fuzz(server) -> None:
    exe = str(SCHEMATHESIS) if SCHEMATHESIS.is_file() else shutil.which("schemathesis")
    assert exe, "schemathesis is a test dependency: pip install -e '.[test]'"
    out = subprocess.run(
        [exe, "run", f"{server.base_url}/openapi.json",
         "--checks", "not_a_server_error,ignored_auth",
         "--header", f"Authorization: Bearer {server.admin_token}",
         "--max-examples", "30", "--seed", "1", "--request-timeout", "20",
         # One worker: two threads' ast.parse (hypothesis describing its lambdas) race in
         # CPython 3.11.7 ("SystemError: AST constructor recursion depth mismatch").
         "--workers", "1",
         "--exclude-path-regex", ".*/events$",  # an endless stream; tested in test_api
         "--no-color"],
        capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stdout[-6000:] + out.stderr[-2000:]
    assert re.search(r"\d+ generated, \d+ passed", out.stdout)
    log = server.log.read_text()
    assert "Traceback" not in log, log[-4000:]


def test_every_mutating_operation_refuses_anonymous_requests(tmp_path) -> None:
    # A server of its own: the fuzzing above trips the failed-auth limiter (429) by design,
    # and there are more mutating operations than the default 20 failures a minute.
    server = LiveServer(tmp_path / "data",
                        env={"FORKFUL_AUTH_FAILURES_PER_MINUTE": "1000"}).start()
    try:
        _every_mutating_operation_refuses_anonymous_requests(server)
    finally:
        server.stop()


def _every_mutating_operation_refuses_anonymous_requests(server) -> None:
    spec = httpx.get(f"{server.base_url}/openapi.json").json()
    mutating = [(m, p) for p, ops in spec["paths"].items() for m in ops if m in MUTATING]
    assert len(mutating) >= 5
    for method, path in mutating:
        url = re.sub(r"\{[^}]+\}", "1", path)
        r = httpx.request(method, f"{server.base_url}{url}", json={"success": True})
        assert r.status_code == 401, (method, path, r.status_code)
        assert spec["paths"][path][method].get("security"), (method, path)
    for path, ops in spec["paths"].items():
        for method in set(ops) - MUTATING:
            assert not ops[method].get("security"), f"reads are open: {method} {path}"


@pytest.mark.parametrize("path", ["/api/sessions/9007199254740993", "/api/sessions/-1",
                                  "/api/demonstrations/0", "/api/sessions/1/proposals/99999"])
def test_out_of_range_ids_are_422(server, path: str) -> None:
    assert httpx.get(f"{server.base_url}{path}").status_code == 422
