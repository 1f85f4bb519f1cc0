"""A CPU-time profiler for ``forkful serve`` replicas, for ``bench/label_profile.py``.

With this folder on ``PYTHONPATH`` and ``FORKFUL_CPU_PROFILE`` naming a folder, each
``forkful serve`` process that starts samples its main thread (the event loop) every
time the process has spent another tick of CPU (``ITIMER_PROF``: CPU time, not wall
time, so a thread waiting in a system call or for the scheduler is not counted). Each
sample is the interrupted Python stack, counted by stack; the counts are written to
``<folder>/prof-<pid>.txt`` (one ``frame;frame;... count`` line a stack) every
:data:`DUMP_S` and at exit. Any other process is left alone.
"""

from __future__ import annotations

import atexit
import collections
import os
import signal
import sys
import sysconfig
import threading
import time
from types import CodeType, FrameType

INTERVAL_S = 0.001  # [s] of CPU between samples (the kernel's tick bounds it from below)
DUMP_S = 2.0  # [s] between writes of the counts
_REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))) + "/"
_STDLIB = sysconfig.get_paths()["stdlib"] + "/"


def _name(code: CodeType) -> str:
    """``function (path:first line)``, the path from its package, the standard library
    or the repository (``asyncio/runners.py``, ``forkful/server/app.py``)."""
    path = code.co_filename
    if "site-packages/" in path:
        path = path.split("site-packages/", 1)[1]
    elif path.startswith(_STDLIB):
        path = path[len(_STDLIB):]
    elif path.startswith(_REPO):
        path = path[len(_REPO):]
    return f"{code.co_name} ({path}:{code.co_firstlineno})"


def start(folder: str) -> None:
    """Sample this process's main thread into ``folder`` (see the module's docstring)."""
    counts: collections.Counter[str] = collections.Counter()
    lock = threading.Lock()

    def sample(_signum: int, frame: FrameType | None) -> None:
        stack = []
        while frame is not None:
            stack.append(_name(frame.f_code))
            frame = frame.f_back
        counts[";".join(reversed(stack))] += 1

    def dump() -> None:
        with lock:
            path = os.path.join(folder, f"prof-{os.getpid()}.txt")
            with open(path + ".tmp", "w") as out:
                out.writelines(f"{k} {v}\n" for k, v in list(counts.items()))
            os.replace(path + ".tmp", path)

    def keep_dumping() -> None:
        while True:
            time.sleep(DUMP_S)
            dump()

    def stop() -> None:
        # Before the interpreter ends: a SIGPROF that arrived once Python had given up
        # its handler would end the process by the signal's default action.
        signal.setitimer(signal.ITIMER_PROF, 0, 0)
        dump()

    signal.signal(signal.SIGPROF, sample)
    signal.setitimer(signal.ITIMER_PROF, INTERVAL_S, INTERVAL_S)
    threading.Thread(target=keep_dumping, name="cpu-profile", daemon=True).start()
    atexit.register(stop)


if os.environ.get("FORKFUL_CPU_PROFILE") and "serve" in sys.argv[1:2]:
    start(os.environ["FORKFUL_CPU_PROFILE"])
