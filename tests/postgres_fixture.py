"""A throwaway PostgreSQL server from Debian's packages, on loopback, for one test module.

Each server is fresh, on a data folder of its own, copied from one ``initdb`` a process
makes the first time it starts one (``initdb`` took 1-3 s a server, and the suite
starts about fifteen); the copy is removed when the process exits.
"""

from __future__ import annotations

import atexit
import functools
import glob
import os
import pwd
import shutil
import subprocess
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
from server_process import free_port

from forkful.server.storage.database import Database


def _bin(name: str) -> str | None:
    found = sorted(glob.glob(f"/usr/lib/postgresql/*/bin/{name}"))
    return found[-1] if found else shutil.which(name)


@functools.cache
def _initialized(initdb: str, prefix: tuple[str, ...]) -> Path:
    """A data folder fresh from ``initdb``, made once a process and removed at its exit:
    each server starts on a copy of it."""
    root = Path(tempfile.mkdtemp(prefix="forkful-initdb-"))
    atexit.register(shutil.rmtree, root, ignore_errors=True)
    if prefix:
        user = pwd.getpwnam("postgres")
        os.chown(root, user.pw_uid, user.pw_gid)
    out = subprocess.run([*prefix, initdb, "-D", str(root / "data"), "-A", "trust", "-U",
                          "forkful", "-E", "UTF8"], capture_output=True, text=True, timeout=120)
    if out.returncode != 0:
        _initialized.cache_clear()
        raise RuntimeError(f"initdb failed: {out.stderr or out.stdout}")
    return root / "data"


@contextmanager
def postgres_server() -> Iterator[str]:
    """Yield a SQLAlchemy URL of a fresh PostgreSQL; raise RuntimeError if it cannot start."""
    initdb, pg_ctl = _bin("initdb"), _bin("pg_ctl")
    if not initdb or not pg_ctl:
        raise RuntimeError("PostgreSQL server binaries not found (apt-get install postgresql)")
    root = Path(tempfile.mkdtemp(prefix="forkful-pg-"))
    data, sock = root / "data", root / "sock"
    sock.mkdir()
    prefix: list[str] = []
    if os.geteuid() == 0:  # PostgreSQL refuses to run as root
        try:
            user = pwd.getpwnam("postgres")
        except KeyError as exc:
            raise RuntimeError("running as root and there is no 'postgres' user") from exc
        os.chown(root, user.pw_uid, user.pw_gid)
        os.chown(sock, user.pw_uid, user.pw_gid)
        prefix = ["runuser", "-u", "postgres", "--"]
    port = free_port()

    def run(*cmd: str) -> None:
        out = subprocess.run([*prefix, *cmd], capture_output=True, text=True, timeout=120)
        if out.returncode != 0:
            raise RuntimeError(f"{cmd[0]} failed: {out.stderr or out.stdout}")

    def stop() -> None:
        if (data / "postmaster.pid").exists():
            subprocess.run([*prefix, pg_ctl, "-D", str(data), "-m", "immediate", "stop"],
                           capture_output=True, timeout=60)
        shutil.rmtree(root, ignore_errors=True)

    try:
        # (cp -a keeps the owner, PostgreSQL's user, and the folder's 0700)
        run("cp", "-a", str(_initialized(initdb, tuple(prefix))), str(data))
        run(pg_ctl, "-D", str(data), "-l", str(root / "log"), "-w", "-t", "60", "-o",
            f"-p {port} -k {sock} -c listen_addresses=127.0.0.1 -c fsync=on", "start")
        time.sleep(0.2)
    except (RuntimeError, subprocess.TimeoutExpired, FileNotFoundError) as exc:
        stop()
        raise RuntimeError(str(exc)) from exc
    except BaseException:  # a start cut short (a signal) may have left the server running
        stop()
        raise
    try:
        yield f"postgresql://forkful@127.0.0.1:{port}/postgres"
    finally:
        stop()


@contextmanager
def postgres_store() -> Iterator[Database]:
    """A store on a fresh PostgreSQL, its tables made; the test skips, saying why, when no
    PostgreSQL can start here."""
    try:
        cm = postgres_server()
        url = cm.__enter__()
    except RuntimeError as exc:
        pytest.skip(f"PostgreSQL could not be started here: {exc}")
    db = Database(url)
    try:
        db.create_all()
        yield db
    finally:
        db.dispose()
        cm.__exit__(None, None, None)
