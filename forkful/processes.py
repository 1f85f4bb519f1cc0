"""Worker processes end with the server that started them.

A ``kill -9`` of ``forkful serve`` runs no clean-up, and a spawned worker (about
330 MB with PyBullet loaded) would live on. :func:`die_with_parent` is called first
thing in each worker: on Linux the kernel kills it when its parent goes
(``PR_SET_PDEATHSIG``), and everywhere a watch thread notices the parent is gone
(this process was handed to another parent) and exits within ``POLL_S``.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading

POLL_S = 0.5  # [s] how often the watch thread looks at the parent
_PR_SET_PDEATHSIG = 1


def die_with_parent(parent_pid: int) -> None:
    """Make this process exit when ``parent_pid`` is no longer its parent."""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:  # the parent died before the signal was armed
        os._exit(0)

    def watch() -> None:
        while os.getppid() == parent_pid:
            threading.Event().wait(POLL_S)
        os._exit(0)

    threading.Thread(target=watch, name="forkful-parent-watch", daemon=True).start()
