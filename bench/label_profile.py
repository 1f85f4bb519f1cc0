"""A label's replica CPU by part, from the profiles of ``bench/server.py --profile``.

``bench/server.py --profile [--json] [--clients 100] [--labels 15]`` runs its teaching
pass (two replicas on a throwaway PostgreSQL, safety check off) with a CPU-time profiler
in each replica (``bench/cpu_profiler``: a sample of the event loop's Python stack for
each tick of CPU the process spends). This module sorts the samples of the replicas'
serving into a label's parts (:data:`PARTS`, first fit), each with its share; the bench
prints each share and its ms a label (the share of the pass's measured replica CPU a
label). The profiler itself costs about 15 %, so the ms are the profiled run's: the
shares are the figure. A diagnostic, not a benchmark: there is no goal.
"""

from __future__ import annotations

import collections
from collections.abc import Iterable
from pathlib import Path

#: The folder to put on a replica's ``PYTHONPATH`` (with ``FORKFUL_CPU_PROFILE`` naming
#: where its profile goes) to profile it.
PROFILER = Path(__file__).resolve().parent / "cpu_profiler"

#: A label's parts, each (name, what its samples hold); the first that fits a sample
#: takes it. A rule names frames by ``function (path``, as the profiler writes them.
PARTS: list[tuple[str, list[str]]] = [
    ("the PSPS step", ["propose (forkful/teaching/psps.py"]),
    ("the label's statements (its read; its write and event)",
     ["_label (forkful/server/services/loop_teaching.py", "all_async ("]),
    ("the rest of the label on the loop (search state, rows, session, answer)",
     ["_label (forkful/server/services/loop_teaching.py"]),
    ("the samples GET: its read and the proposal", ["samples_on_loop ("]),
    ("the samples GET: its JSON",
     ["_plain_samples (", "json (forkful/server/api/samples_cache.py"]),
    ("the samples GET: the rest", ["_plain_samples ("]),
    ("the label request around it (body, token, reply)", ["_plain_label ("]),
    ("the ASGI stack of the requests (middleware, routing, sending) and the streams",
     ["run_asgi ("]),
    ("uvicorn's HTTP parsing", ["data_received ("]),
]
LOOP_OWN = "uvloop's own C code (the loop, its sockets)"
REST = "the rest (psycopg's wake-ups, asyncio's callbacks)"
SERVING = "asyncio_run (uvicorn/"  # a replica's frames once it serves


def part_of(frames: list[str]) -> str:
    """The part of a label a sampled stack (outermost frame first) belongs to."""
    for name, needs in PARTS:
        if all(any(f.startswith(n) for f in frames) for n in needs):
            return name
    if frames and frames[-1].startswith("run (asyncio/runners.py"):
        return LOOP_OWN
    return REST


def stacks(paths: Iterable[Path]) -> Iterable[tuple[list[str], int]]:
    """Each profiled stack of the replicas' serving (start-up left out) with its count."""
    for path in paths:
        for line in path.read_text().splitlines():
            stack, _, count = line.rpartition(" ")
            if SERVING in stack:
                yield stack.split(";"), int(count)


def shares(paths: Iterable[Path], top: int = 25) -> dict:
    """The samples, each part's share of them, and the ``top`` functions by samples."""
    parts: collections.Counter[str] = collections.Counter()
    under: collections.Counter[str] = collections.Counter()
    total = 0
    for frames, count in stacks(paths):
        total += count
        parts[part_of(frames)] += count
        for f in set(frames):
            under[f] += count
    if not total:
        raise SystemExit("no replica samples: was bench/cpu_profiler on PYTHONPATH?")
    order = [name for name, _ in PARTS] + [LOOP_OWN, REST]
    return {"samples": total, "parts": {n: parts[n] / total for n in order},
            "top": [{"function": f, "share": c / total}  # (not the frames every one has)
                    for f, c in under.most_common() if c < total][:top]}
