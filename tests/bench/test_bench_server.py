"""bench/server.py ended by a signal stops what it started (issue 33: a timeout's
SIGTERM left its throwaway PostgreSQL running for over an hour)."""

from __future__ import annotations

import importlib.util
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "bench" / "server.py"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return Path(f"/proc/{pid}").is_dir() and "zombie" not in Path(
        f"/proc/{pid}/status").read_text().lower()


def _ours(tmp: Path) -> list[int]:
    """Processes whose command line names ``tmp``: the bench's servers and PostgreSQL."""
    out = []
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit():
            try:
                if str(tmp) in (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode():
                    out.append(int(proc.name))
            except OSError:
                continue
    return out


def test_a_sigterm_stops_its_postgres_and_its_servers() -> None:
    if not any(Path("/usr/lib/postgresql").glob("*/bin/initdb")):
        pytest.skip("no PostgreSQL server binaries (apt-get install postgresql)")
    # The bench's temporary folders go here; PostgreSQL runs as its own user, so the
    # folder must be one it can enter (pytest's tmp_path is private to root).
    tmp = Path(tempfile.mkdtemp(prefix="forkful-bench-test-"))
    tmp.chmod(0o755)
    bench = subprocess.Popen([sys.executable, str(BENCH), "--replicas", "1", "--clients", "1",
                              "--labels", "2", "--fanout", "0", "--saturation-clients", "1"],
                             env={**os.environ, "TMPDIR": str(tmp)},
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    postmaster: int | None = None
    try:
        deadline = time.monotonic() + 180
        while postmaster is None and time.monotonic() < deadline and bench.poll() is None:
            for file in tmp.glob("forkful-pg-*/data/postmaster.pid"):
                text = file.read_text()  # initdb's single-user backend writes a pid < 0
                if "ready" in text and int(text.split()[0]) > 0:
                    postmaster = int(text.split()[0])
            time.sleep(0.2)
        assert postmaster is not None and _alive(postmaster), bench.stderr
        bench.send_signal(signal.SIGTERM)
        bench.wait(timeout=120)
        assert not _alive(postmaster)  # its PostgreSQL is stopped
        assert not list(tmp.glob("forkful-pg-*"))  # and its folder is gone
        assert not [p for p in _ours(tmp) if _alive(p)]  # no server or worker is left
    finally:
        if bench.poll() is None:
            bench.kill()
        for pid in _ours(tmp):
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
        shutil.rmtree(tmp, ignore_errors=True)


def test_a_client_process_leaves_its_imports_out_of_the_collector(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The clients' heap from their imports is frozen before they label, and the pass
    reports the collector's longest pause: a full collection of it had stopped every
    client of a process for 50-110 ms, and set the teaching pass's p99."""
    import gc
    import importlib.util

    spec = importlib.util.spec_from_file_location("bench_server_gc", BENCH)
    assert spec is not None and spec.loader is not None
    bench = importlib.util.module_from_spec(spec)
    monkeypatch.syspath_prepend(str(BENCH.parents[1] / "tests"))
    spec.loader.exec_module(bench)
    try:
        frozen = bench.freeze_heap()
        # The imports, at least; frozen objects that die leave the count (another thread's,
        # such as pytest-xdist's channel, may meanwhile), and nothing else joins it.
        assert frozen > 1000 and frozen * 0.99 < gc.get_freeze_count() <= frozen
        pauses = bench.CollectorPauses()
        gc.collect()
        pauses.close()
        assert pauses.longest_ms > 0.0
        callbacks = len(gc.callbacks)
        gc.collect()  # closed: it hears no more
        assert len(gc.callbacks) == callbacks and pauses._heard not in gc.callbacks
    finally:
        gc.unfreeze()


def test_a_process_a_signal_kept_out_of_the_deployment_is_stopped_with_it(
        tmp_path: Path) -> None:
    """A signal that lands while ``Popen`` returns raises before the process is in
    ``procs`` (seen once in CI: a replica left running). Everything a deployment starts
    carries its mark, and closing it stops those too."""
    spec = importlib.util.spec_from_file_location("bench_server", BENCH)
    assert spec is not None and spec.loader is not None
    bench_server = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench_server)

    stray = subprocess.Popen(["sleep", "600"],
                             env={**os.environ, bench_server.MARK: str(tmp_path)})
    other = subprocess.Popen(["sleep", "600"],
                             env={**os.environ, bench_server.MARK: str(tmp_path / "x")})
    try:
        deployment = bench_server.Deployment.__new__(bench_server.Deployment)
        deployment.root, deployment.url, deployment.procs = tmp_path, "", []
        deployment.close()
        assert stray.wait(timeout=30) == -signal.SIGKILL
        assert other.poll() is None  # another deployment's is left alone
    finally:
        for proc in (stray, other):
            proc.kill()
            proc.wait()
