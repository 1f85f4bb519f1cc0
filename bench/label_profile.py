"""Diagnostic: where a label's replica CPU goes, by part, in the teaching pass.

    python bench/label_profile.py [--json] [--clients 100] [--labels 15] [--think 0.5:1.5]

Runs ``bench/server.py``'s teaching pass (two replicas on a throwaway PostgreSQL, safety
check off) with a CPU-time profiler in each replica (``bench/cpu_profiler``: a sample
of the event loop's Python stack for each tick of CPU the process spends), then sorts
the samples of the replicas' serving into a label's parts (:data:`PARTS`) and prints
each part's share, and its ms a label (the share of the pass's measured replica CPU a
label). The profiler itself costs about 15 %, so the ms are the profiled run's. The
shares are the figure; ``--json`` gives ``parts`` (part -> share), ``samples``,
``cpu_ms_per_label`` and ``top`` (the functions with the most samples under them).
Not a benchmark: there is no goal, it tells where to look.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import sys
import tempfile
from collections.abc import Iterable
from pathlib import Path

BENCH = Path(__file__).resolve().parent
sys.path.insert(0, str(BENCH))
import server as bench  # noqa: E402  (bench/server.py: its deployment and its pass)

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
                    for f, c in under.most_common(top + 10) if c < total][:top]}


def run(clients: int, labels: int, think: tuple[float, float]) -> dict:
    with tempfile.TemporaryDirectory(prefix="forkful-profile-") as tmp, \
            bench.postgres_server() as url:
        folder = Path(tmp) / "profiles"
        folder.mkdir()
        os.environ["FORKFUL_CPU_PROFILE"] = str(folder)  # the replicas inherit both
        os.environ["PYTHONPATH"] = os.pathsep.join(
            [str(BENCH / "cpu_profiler"), *filter(None, [os.environ.get("PYTHONPATH")])])
        try:
            deployment = bench.Deployment(Path(tmp), url, 2)
        finally:
            del os.environ["FORKFUL_CPU_PROFILE"]
        try:
            teaching = bench.run_pass("teaching", deployment, 2, clients, labels, think,
                                      "off", watch_events=True)
        finally:
            deployment.close()
        out = shares(sorted(folder.glob("prof-*.txt")))
    return {"benchmark": "label_profile", **out,
            "cpu_ms_per_label": teaching["api_cpu_ms_per_label"],
            "labels": teaching["labels"], "clients": clients}


def main(argv: list[str] | None = None) -> int:
    bench.end_cleanly_on_signals()  # whatever ends the run, what it started is stopped
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print machine-readable figures")
    parser.add_argument("--clients", type=int, default=100, help="teaching-pass clients (100)")
    parser.add_argument("--labels", type=int, default=15, help="labels per client (15)")
    parser.add_argument("--think", type=bench._think, default=(0.5, 1.5),
                        help="pause between a client's labels, MIN:MAX seconds (0.5:1.5)")
    args = parser.parse_args(argv)
    if args.clients < 1 or args.labels < 2:
        raise SystemExit("--clients must be at least 1, --labels at least 2")
    out = run(args.clients, args.labels, args.think)
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    ms = out["cpu_ms_per_label"]
    print(f"a label's replica CPU by part: {out['samples']} samples, {out['labels']} labels, "
          f"{ms:.2f} ms a label with the profiler on")
    print(f"{'part':<80} {'share':>6} {'ms':>6}")
    for name, share in out["parts"].items():
        print(f"{name:<80} {100 * share:5.1f}% {share * ms:6.2f}")
    print("functions with the most samples under them:")
    for row in out["top"][:15]:
        print(f"  {100 * row['share']:5.1f}%  {row['function']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
