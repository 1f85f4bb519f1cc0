"""Benchmark: label -> next proposal latency of ``forkful serve`` under 20 concurrent clients.

    python bench/server.py [--json] [--clients 20] [--labels 15] [--think 0.5:1.5]

Starts a real ``forkful serve`` (uvicorn on loopback, a fresh SQLite store unless a URL
is given), uploads a 5-joint x 2000-sample kinesthetic demonstration (Pepper's arm at
100 Hz) and opens one teaching session per client. Every client then labels its own
session's current proposal, waits, and labels the next one. A label's latency is
the time until the next proposal's 2000 x 5 samples have arrived: the small label
reply names them, and the client fetches them from its ``samples_url`` (before
2026-12-16 the reply carried them inline). ``label_reply_bytes`` is the largest
label reply of the pass.

Two passes run in one go. **teaching**: each client thinks 0.5-1.5 s between labels,
as a fast person on a tablet does; a person watching a replay takes longer. This
pass is judged against the goal, p99 <= 50 ms. **saturation**: the same clients with
no pause at all, closed loop. This measures capacity (labels/s) and the queueing that
capacity implies. The ratio column is p99 over the goal.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import random
import re
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx

try:  # the clients parse 2000 x 5 samples per reply; orjson keeps the harness out of the way
    from orjson import loads as parse_json
except ImportError:  # pragma: no cover
    from json import loads as parse_json

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from forkful.server.teaching.synthetic import kinesthetic_demo

GOAL_P99_MS = 50.0
#: Client threads are spread over processes, as 20 tablets do not share one interpreter.
CLIENT_PROCESSES = 4
FORKFUL = Path(sys.executable).with_name("forkful")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_server(data_dir: Path, database_url: str | None) -> tuple[subprocess.Popen, str, str]:
    port = _free_port()
    cmd = [str(FORKFUL) if FORKFUL.is_file() else "forkful", "serve", "--data-dir",
           str(data_dir), "--port", str(port), "--log-level", "warning", "--viser-port", "0"]
    if database_url:
        cmd += ["--database-url", database_url]
    log = data_dir / "server.log"
    data_dir.mkdir(parents=True, exist_ok=True)
    proc = subprocess.Popen(cmd, stdout=log.open("wb"), stderr=subprocess.STDOUT,
                            env={**os.environ, "FORKFUL_SEED": "false"})
    base = f"http://127.0.0.1:{port}"
    for _ in range(300):
        try:
            if httpx.get(f"{base}/api/health", timeout=1).status_code == 200:
                break
        except httpx.HTTPError:
            time.sleep(0.1)
    else:
        proc.kill()
        raise SystemExit(f"server did not start:\n{log.read_text()}")
    token = re.findall(r"^\s+(fk_[A-Za-z0-9_-]+)\s*$", log.read_text(), re.M)
    if not token:
        proc.kill()
        raise SystemExit("no admin token printed: use a fresh --database-url")
    return proc, base, token[0]


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    k = (len(ordered) - 1) * q
    lo, hi = int(k), min(int(k) + 1, len(ordered) - 1)
    return ordered[lo] + (ordered[hi] - ordered[lo]) * (k - lo)


def client_group(base: str, token: str, sessions: list[int], labels: int,
                 think: tuple[float, float], start_at: float,
                 ) -> tuple[list[float], list[float], list[str], list[int]]:
    """One client process: a thread per session, each labelling ``labels`` proposals."""
    auth = {"Authorization": f"Bearer {token}"}
    latencies: list[float] = []
    server_ms: list[float] = []
    reply_bytes: list[int] = []
    errors: list[str] = []
    lock = threading.Lock()

    def client(sid: int) -> None:
        pause = random.Random(sid)
        with httpx.Client(base_url=base, headers=auth, timeout=60) as c:

            def checked(n: int) -> None:  # as the tablet does: answer once it is checked
                while c.get(f"/api/sessions/{sid}").json()["current_proposal"]["safety"] == \
                        "checking":
                    time.sleep(0.25)

            current = c.get(f"/api/sessions/{sid}").json()["current_proposal"]
            time.sleep(max(0.0, start_at - time.time()) + pause.uniform(0, think[1]))
            for _ in range(labels):
                if current["safety"] == "checking":
                    checked(current["n"])
                t0 = time.perf_counter()
                r = c.post(f"/api/sessions/{sid}/proposals/{current['n']}/label",
                           json={"success": current["delta"] <= 0.05})
                body = parse_json(r.content)
                if r.status_code != 200 or body["next_proposal"] is None:
                    with lock:
                        errors.append(f"{r.status_code}: {r.text[:200]}")
                    return
                # The small reply names the samples; the client fetches them (cacheable).
                samples = parse_json(c.get(body["next_proposal"]["samples_url"]).content)
                elapsed = time.perf_counter() - t0
                assert len(samples["positions"]) == 2000
                current = body["next_proposal"]
                timing = r.headers.get("server-timing", "dur=nan").split("dur=")[1]
                with lock:
                    latencies.append(elapsed * 1e3)
                    server_ms.append(float(timing))
                    reply_bytes.append(len(r.content))
                time.sleep(pause.uniform(*think))

    threads = [threading.Thread(target=client, args=(sid,)) for sid in sessions]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return latencies, server_ms, errors, reply_bytes


def run(clients: int, labels: int, database_url: str | None,
        think: tuple[float, float], safety_check: str = "auto") -> dict:
    with tempfile.TemporaryDirectory(prefix="forkful-bench-") as tmp:
        proc, base, token = start_server(Path(tmp), database_url)
        try:
            auth = {"Authorization": f"Bearer {token}"}
            demo = kinesthetic_demo(n=2000, robot="pepper_left_arm", rate_hz=100.0, seed=1)
            with httpx.Client(base_url=base, headers=auth, timeout=60) as c:
                demo_id = c.post("/api/demonstrations", json={
                    "robot": "pepper_left_arm", "times": demo.times.tolist(),
                    "positions": demo.positions.tolist(), "name": "bench 5x2000"}).json()["id"]
                sessions = [c.post("/api/sessions", json={
                    "demonstration_id": demo_id, "delta0": 0.01,
                    "max_iterations": labels + 1, "safety_check": safety_check}).json()["id"]
                    for _ in range(clients)]
            start_at = time.time() + 2.0
            groups = [sessions[i::CLIENT_PROCESSES] for i in range(CLIENT_PROCESSES)]
            with multiprocessing.get_context("spawn").Pool(CLIENT_PROCESSES) as pool:
                results = pool.starmap(client_group, [(base, token, g, labels, think, start_at)
                                                      for g in groups if g])
            wall = time.time() - start_at  # from the moment every client may start
            latencies = [x for r in results for x in r[0]]
            server_ms = [x for r in results for x in r[1]]
            errors = [x for r in results for x in r[2]]
            reply_bytes = [x for r in results for x in r[3]]
        finally:
            proc.terminate()
            proc.wait(10)
    if errors:
        raise SystemExit(f"{len(errors)} labels failed, first: {errors[0]}")
    p99 = percentile(latencies, 0.99)
    return {
        "pass": "teaching" if think[1] > 0 else "saturation", "safety_check": safety_check,
        "think_s": list(think), "clients": clients, "labels": len(latencies),
        "demonstration": "5 joints x 2000 samples", "database": database_url or "sqlite",
        "p50_ms": percentile(latencies, 0.50), "p95_ms": percentile(latencies, 0.95),
        "p99_ms": p99, "max_ms": max(latencies), "mean_ms": statistics.fmean(latencies),
        "server_p50_ms": percentile(server_ms, 0.50), "server_p99_ms": percentile(server_ms, 0.99),
        "labels_per_s": len(latencies) / wall, "goal_p99_ms": GOAL_P99_MS,
        "p99_over_goal": p99 / GOAL_P99_MS, "met": p99 <= GOAL_P99_MS,
        "label_reply_bytes": max(reply_bytes),
    }


def _think(text: str) -> tuple[float, float]:
    lo, _, hi = text.partition(":")
    return float(lo), float(hi or lo)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print machine-readable figures")
    parser.add_argument("--clients", type=int, default=20)
    parser.add_argument("--labels", type=int, default=15, help="labels per client")
    parser.add_argument("--think", type=_think, default=(0.5, 1.5),
                        help="pause between a client's labels, MIN:MAX seconds (0.5:1.5)")
    parser.add_argument("--database-url", default=None, help="default: a fresh SQLite file")
    parser.add_argument("--safety-check", choices=("auto", "warn", "off"), default="auto",
                        help="the sessions' simulation check (auto, the default, checks "
                             "every proposal in a worker process)")
    args = parser.parse_args(argv)
    passes = [run(args.clients, args.labels, args.database_url, args.think, args.safety_check),
              run(args.clients, args.labels, args.database_url, (0.0, 0.0), args.safety_check)]
    if args.json:
        print(json.dumps({"benchmark": "server", "goal_p99_ms": GOAL_P99_MS,
                          "met": passes[0]["met"], "passes": passes}, indent=2))
        return 0
    print(f"label -> next proposal: {args.clients} concurrent clients x {args.labels} labels, "
          f"5 joints x 2000 samples, {args.database_url or 'SQLite'}, "
          f"safety check {args.safety_check}")
    head = (f"{'pass':<11} {'think s':>9} {'p50 ms':>8} {'p95 ms':>8} {'p99 ms':>8} "
            f"{'max ms':>8} {'server p50':>11} {'server p99':>11} {'labels/s':>9} "
            f"{'p99/goal':>9}")
    print(head)
    print("-" * len(head))
    for r in passes:
        think = "-".join(f"{v:g}" for v in r["think_s"])
        print(f"{r['pass']:<11} {think:>9} {r['p50_ms']:>8.1f} {r['p95_ms']:>8.1f} "
              f"{r['p99_ms']:>8.1f} {r['max_ms']:>8.1f} {r['server_p50_ms']:>11.1f} "
              f"{r['server_p99_ms']:>11.1f} {r['labels_per_s']:>9.1f} "
              f"{r['p99_over_goal']:>9.2f}")
    print(f"goal (teaching pass): p99 <= {GOAL_P99_MS:g} ms: "
          f"{'met' if passes[0]['met'] else 'NOT met'}")
    reply = max(r["label_reply_bytes"] for r in passes)
    print(f"largest label reply: {reply} bytes (goal <= 5000: "
          f"{'met' if reply <= 5000 else 'NOT met'})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
