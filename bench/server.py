"""Benchmark: label -> next proposal latency of ``forkful serve`` replicas under many clients.

    python bench/server.py [--json] [--replicas 2] [--clients 100] [--labels 15]
                           [--think 0.5:1.5] [--database-url URL|sqlite] [--safety-check off]
    python bench/server.py --profile [--json] [--clients 100] [--labels 15]

``--profile`` runs only the teaching pass, with a CPU-time profiler in each replica, and
gives a label's replica CPU by part (``bench/label_profile.py``): a diagnostic, no goal.

Starts real ``forkful serve`` replicas (uvicorn on loopback) over one store: a
throwaway PostgreSQL server by default (Debian's binaries), or the URL given
(``sqlite`` for a fresh SQLite file, one replica only), and one ``forkful worker``
per replica for the safety checks. It uploads a 5-joint x 2000-sample kinesthetic
demonstration (Pepper's arm at 100 Hz) and opens one teaching session per client.
Every client then labels its own session's current proposal, once its check is
done, waits, and labels the next one, each request going to the next replica in
turn (as a load balancer would send it). A label's latency is the time until the next
proposal's 2000 x 5 samples have arrived: the small label reply names them, and the
client fetches them from its ``samples_url``. ``label_reply_bytes`` is the largest
label reply.

Passes, in one run:
- **teaching** on all replicas: each client thinks 0.5-1.5 s between labels, as a fast
  person on a tablet does. Judged against p99 <= 50 ms. The client processes freeze
  their imports' heap first, so that the harness's garbage collector does not stall 25
  clients at once (``client_gc_pause_max_ms`` reports its longest pause).
- **tablet** on all replicas, paced as the teaching pass: each client labels as the
  tablet page does, one POST whose reply (``samples=inline``) brings the session's
  history and the next proposal's samples. Its CPU a label is reported beside the
  teaching pass's (``tablet_cpu_ms_per_label``, ``tablet_to_teaching``), not judged.
- **saturation** on one replica, then on all: no pause at all, closed loop. The ratio
  of their throughputs is reported, not judged: on a 2-core machine the replicas,
  PostgreSQL and the clients share the cores (issue 33 dropped that goal).
- **cross-replica events**, during the teaching pass: for a few sessions, an SSE
  client on another replica than the one that took each label; the delay from the
  label's reply to that replica's ``label`` event (0 if the event came first). Judged
  against p99 <= 100 ms.
- **floor**: ``bench/floor_app.py``, a bare FastAPI POST that writes one row to the same
  store, closed loop. A label's replica CPU in the teaching pass is judged against
  <= 4 ms, and against <= 4x the floor's (``ratio_to_floor``); ``--json`` gives
  ``cpu_ms_per_label`` (replica, postgres, clients, workers), ``floor_ms_per_label`` and
  ``capacity``, the labels/s per core projected to 4-, 8- and 16-core machines. The same
  app's bare samples GET (one 80 kB row read, its 10^4 floats rendered) is measured too:
  with the POST and the PSPS step it gives a label's own bare parts (``label_floor_ms``,
  ``label_floor_to_floor``, ``ratio_to_label_floor``), reported, not judged. Last, the
  same POST at the teaching pass's pace (``floor.paced``: as many clients, the same
  pauses, so about as many requests a second as each replica takes): a lone request
  costs more than one in a closed loop, so ``ratio_to_paced_floor`` sets the teaching
  pass's label against a floor under the same load, beside ``ratio_to_floor``. On
  PostgreSQL, a label's two bare requests also run at that pace as a replica takes them
  (Starlette routes, one statement each awaited on the event loop): with the PSPS step
  they are the least a label costs on this machine at this pace
  (``paced_label_floor_ms``, ``ratio_to_paced_label_floor``), reported, not judged.
- **the PSPS step alone**: the next proposal computed in this process on the same
  demonstration and δ sequence (``psps_step_ms``): the part of a label no server can cut.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import http.client
import json
import multiprocessing
import os
import random
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import httpx

try:  # the clients parse 2000 x 5 samples per reply; orjson keeps the harness out of the way
    from orjson import loads as parse_json
except ImportError:  # pragma: no cover
    from json import loads as parse_json

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path[:0] = [str(REPO / "tests"), str(REPO / "tests" / "server"), str(REPO / "bench")]

import label_profile  # noqa: E402  (bench/label_profile.py, beside this file)
from postgres_fixture import postgres_server  # noqa: E402  (the tests' throwaway server)
from server_process import end_cleanly_on_signals, free_port  # noqa: E402

from forkful.teaching.worlds.synthetic import kinesthetic_demo  # noqa: E402

GOAL_P99_MS = 50.0  # teaching pass
GOAL_LABEL_CPU_MS = 4.0  # replica CPU a label (issue 33)
GOAL_RATIO_TO_FLOOR = 4.0  # ... and at most 4x a bare FastAPI POST that writes one row
FLOOR_CLIENTS, FLOOR_REQUESTS = 8, 150  # the floor's closed-loop threads, POSTs each
DELTA0, SUCCESS_UP_TO = 0.01, 0.05  # [rad] the sessions' first δ; clients say success up to
GOAL_EVENT_P99_MS = 100.0  # label accepted -> SSE heard on another replica
GOAL_REPLY_BYTES = 5000
#: Client threads are spread over processes, as tablets do not share one interpreter.
CLIENT_PROCESSES = 4
EVENT_SESSIONS = 8  # sessions also watched over SSE on another replica
FORKFUL = Path(sys.executable).with_name("forkful")


def _forkful(*args: str) -> list[str]:
    return [str(FORKFUL) if FORKFUL.is_file() else "forkful", *args]


#: In the environment of every process a deployment starts: a signal that lands while
#: ``Popen`` returns leaves a process that ``procs`` does not hold, and ``close`` finds it.
MARK = "FORKFUL_BENCH_DEPLOYMENT"


def _marked(root: Path) -> list[int]:
    """The processes whose environment names this deployment (``MARK``)."""
    mark = f"{MARK}={root}".encode()
    found = []
    for environ in Path("/proc").glob("[0-9]*/environ"):
        try:
            if mark in environ.read_bytes().split(b"\0"):
                found.append(int(environ.parent.name))
        except OSError:
            continue
    return found


class Deployment:
    """``replicas`` ``forkful serve`` processes (and as many workers) over one store, with
    ``env`` added to their environment."""

    def __init__(self, root: Path, database_url: str, replicas: int,
                 env: dict[str, str] | None = None) -> None:
        self.root, self.url, self.procs = root, database_url, []
        self.env = env or {}
        try:
            self._start(replicas)
        except BaseException:  # a start cut short (a signal, a failure) leaves nothing
            self.close()
            raise

    def _start(self, replicas: int) -> None:
        root, database_url = self.root, self.url
        self.bases: list[str] = []
        self.api_pids: list[int] = []
        self.worker_pids: list[int] = []
        self.token = ""
        sqlite = database_url.startswith("sqlite")
        # Every client is on loopback: one address, so its stream cap is lifted.
        env = {**os.environ, **self.env, "FORKFUL_SEED": "false",
               "FORKFUL_SSE_PER_ADDRESS": "5000",
               "FORKFUL_SSE_TOTAL": "10000", MARK: str(root)}
        for i in range(replicas):
            port = free_port()
            log = root / f"api{i}.log"
            self.procs.append(subprocess.Popen(
                _forkful("serve", "--data-dir", str(root / "data"), "--port", str(port),
                         "--log-level", "warning", "--viser-port", "0", "--database-url",
                         database_url), stdout=log.open("wb"), stderr=subprocess.STDOUT,
                env=env))
            self.api_pids.append(self.procs[-1].pid)
            base = f"http://127.0.0.1:{port}"
            self._wait(base, log)
            self.bases.append(base)
            if i == 0:
                token = re.findall(r"^\s+(fk_[A-Za-z0-9_-]+)\s*$", log.read_text(), re.M)
                if not token:
                    raise SystemExit("no admin token printed: give a fresh --database-url")
                self.token = token[0]
            if not sqlite:
                wlog = root / f"worker{i}.log"
                self.procs.append(subprocess.Popen(
                    _forkful("worker", "--database-url", database_url),
                    stdout=wlog.open("wb"), stderr=subprocess.STDOUT, env=env))
                self.worker_pids.append(self.procs[-1].pid)

    def _wait(self, base: str, log: Path) -> None:
        for _ in range(600):
            try:
                if httpx.get(f"{base}/api/health", timeout=1).status_code == 200:
                    return
            except httpx.HTTPError:
                pass
            time.sleep(0.1)
        raise SystemExit(f"server did not start:\n{log.read_text()}")

    def close(self) -> None:
        for proc in self.procs:
            proc.terminate()
        for proc in self.procs:
            try:
                proc.wait(20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(20)
        for pid in _marked(self.root):  # any that a signal kept out of ``procs``
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    k = (len(ordered) - 1) * q
    lo, hi = int(k), min(int(k) + 1, len(ordered) - 1)
    return ordered[lo] + (ordered[hi] - ordered[lo]) * (k - lo)


def _tree(pid: int) -> list[int]:
    """``pid`` and its descendants (from /proc)."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        todo += children.get(p, [])
    return out


def _stat_cpu(stats: list[Path], reaped: bool = False) -> float:
    """User + system CPU [s] so far of the processes or threads of these ``stat`` files
    (one that is gone counts nothing), with ``reaped`` that of each process's children
    that have ended and been waited for too (a thread's ``stat`` has its process's)."""
    tick = os.sysconf("SC_CLK_TCK")
    total = 0.0
    for stat in stats:
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        total += sum(int(f) for f in fields[11:15 if reaped else 13]) / tick
    return total


def cpu_seconds(pids: list[int]) -> float:
    """User + system CPU [s] of these processes and their descendants so far, those that
    ended included: a PostgreSQL backend whose connection closed counts in its
    postmaster's, where it counted nothing (a pass's PostgreSQL CPU could come out
    negative, the backends of its first reading gone by its last)."""
    return _stat_cpu([Path(f"/proc/{pid}/stat")
                      for pid in {p for root in pids for p in _tree(root)}], reaped=True)


def loop_cpu_seconds(pids: list[int]) -> float:
    """User + system CPU [s] so far of these processes' main threads (a replica's event
    loop: what is not it is its listener, its worker threads and its children)."""
    return _stat_cpu([Path(f"/proc/{pid}/task/{pid}/stat") for pid in pids])


def postgres_pids() -> list[int]:
    """The PostgreSQL server processes on this machine (the bench's own, on a quiet one)."""
    pids = []
    for comm in Path("/proc").glob("[0-9]*/comm"):
        try:
            if comm.read_text().strip() == "postgres":
                pids.append(int(comm.parent.name))
        except OSError:
            continue
    return pids


def wal_bytes(url: str) -> float | None:
    """PostgreSQL's write-ahead log position [bytes]: what the writes so far weighed."""
    if url.startswith("sqlite"):
        return None
    import psycopg

    with psycopg.connect(url.replace("postgresql+psycopg://", "postgresql://"),
                         autocommit=True) as conn:
        row = conn.execute("SELECT pg_wal_lsn_diff(pg_current_wal_lsn(), '0/0')").fetchone()
    return float(row[0])


class LeanClient:
    """One keep-alive HTTP/1.1 connection to one replica, on the standard library: a
    tablet's cost is its own, so the harness spends as little of the machine's two cores
    as it can (httpx cost it 8 ms a label, a quarter of the machine's work)."""

    def __init__(self, base: str, token: str) -> None:
        self.host, _, port = base.removeprefix("http://").partition(":")
        self.port = int(port)
        self.headers = {"Authorization": f"Bearer {token}", "Content-Type": "application/json"}
        self.conn = http.client.HTTPConnection(self.host, self.port, timeout=60)

    def request(self, method: str, path: str, body: bytes | None = None
                ) -> tuple[int, http.client.HTTPMessage, bytes]:
        for attempt in (0, 1):  # a connection the server closed is opened again once
            try:
                self.conn.request(method, path, body=body, headers=self.headers)
                r = self.conn.getresponse()
                return r.status, r.headers, r.read()
            except (http.client.RemoteDisconnected, ConnectionResetError, BrokenPipeError):
                self.conn.close()
                self.conn = http.client.HTTPConnection(self.host, self.port, timeout=60)
                if attempt:
                    raise
        raise AssertionError("unreachable")

    def close(self) -> None:
        self.conn.close()


class CollectorPauses:
    """The longest pause of this process's garbage collector [ms] since it was made
    (``gc.callbacks``; every thread of the process waits while the collector runs)."""

    def __init__(self) -> None:
        self.longest_ms = 0.0
        self._start = 0.0
        gc.callbacks.append(self._heard)

    def _heard(self, phase: str, _info: dict) -> None:
        if phase == "start":
            self._start = time.perf_counter()
        else:
            self.longest_ms = max(self.longest_ms, (time.perf_counter() - self._start) * 1e3)

    def close(self) -> None:
        gc.callbacks.remove(self._heard)


def freeze_heap() -> int:
    """Leave what this process holds now (its imports) out of the collector's passes from
    here on; returns how many objects that is. A client process holds about 84 000 once
    it has imported this module, and each full collection scanned them all: 50-110 ms
    with its 25 client threads stopped, which set the teaching pass's p99 (a tablet has
    its own browser, and no 25 others waiting on its collector)."""
    gc.collect()
    gc.freeze()
    return gc.get_freeze_count()


def client_group(bases: list[str], token: str, sessions: list[int], labels: int,
                 think: tuple[float, float], start_at: float, tablet: bool = False,
                 ) -> tuple[list[float], list[float], list[str], list[int], float, float]:
    """One client process: a thread per session, each labelling ``labels`` proposals,
    every request to the next replica in turn; with ``tablet``, as the tablet page does
    (``samples=inline``: the reply brings the session's history and the next samples, no
    GET). Also its CPU time [s] and its collector's longest pause [ms]."""
    freeze_heap()
    pauses = CollectorPauses()
    cpu0 = time.process_time()
    latencies: list[float] = []
    server_ms: list[float] = []
    reply_bytes: list[int] = []
    errors: list[str] = []
    lock = threading.Lock()

    def client(sid: int) -> None:
        pause = random.Random(sid)
        turn = [sid]
        clients = [LeanClient(b, token) for b in bases]

        def next_client() -> LeanClient:
            turn[0] += 1
            return clients[turn[0] % len(clients)]

        def current_proposal() -> dict:
            return parse_json(next_client().request(
                "GET", f"/api/sessions/{sid}")[2])["current_proposal"]

        try:
            current = current_proposal()
            time.sleep(max(0.0, start_at - time.time()) + pause.uniform(0, think[1]))
            for _ in range(labels):
                while current["safety"] == "checking":  # as the tablet: answer once checked
                    time.sleep(0.25)
                    current = current_proposal()
                answer = b'{"success": true}' if current["delta"] <= SUCCESS_UP_TO else \
                    b'{"success": false}'
                t0 = time.perf_counter()
                status, headers, content = next_client().request(
                    "POST", f"/api/sessions/{sid}/proposals/{current['n']}/label"
                    + ("?samples=inline" if tablet else ""), answer)
                body = parse_json(content)
                if status != 200 or body["next_proposal"] is None:
                    with lock:
                        errors.append(f"{status}: {content[:200]!r}")
                    return
                # The small reply names the samples; the client fetches them (cacheable),
                # or, as the tablet, has them in the reply.
                samples = body["next_proposal"] if tablet else parse_json(next_client().request(
                    "GET", body["next_proposal"]["samples_url"])[2])
                elapsed = time.perf_counter() - t0
                assert len(samples["positions"]) == 2000
                current = body["next_proposal"]
                timing = (headers.get("server-timing") or "dur=nan").split("dur=")[1]
                with lock:
                    latencies.append(elapsed * 1e3)
                    server_ms.append(float(timing))
                    reply_bytes.append(len(content))
                time.sleep(pause.uniform(*think))
        finally:
            for c in clients:
                c.close()

    threads = [threading.Thread(target=client, args=(sid,)) for sid in sessions]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    pauses.close()
    return latencies, server_ms, errors, reply_bytes, time.process_time() - cpu0, \
        pauses.longest_ms


def hear_labels(base: str, sid: int, last: int, ready: threading.Semaphore,
                heard: dict[int, float]) -> None:
    """Stream session ``sid``'s events from ``base``: release ``ready`` once the stream
    is open, note when each ``label`` event arrives (``heard[n]``, perf_counter [s]),
    return after label ``last``."""
    with httpx.Client(base_url=base, timeout=None) as c, \
            c.stream("GET", f"/api/sessions/{sid}/events") as r:
        event = ""
        for line in r.iter_lines():
            if line.startswith("event:"):
                event = line[6:].strip()
                if event == "state":
                    ready.release()
            elif line.startswith("data:") and event == "label":
                n = json.loads(line[5:])["labelled"]
                heard[n] = time.perf_counter()
                if n >= last:
                    return


class EventWatch:
    """Sessions labelled on one replica and watched over SSE on another: the delay from
    each label's reply to the other replica's event [ms], all on this process's clock."""

    def __init__(self, bases: list[str], token: str, sessions: list[int], labels: int,
                 think: tuple[float, float]) -> None:
        self.bases, self.token, self.sessions = bases, token, sessions
        self.labels, self.think = labels, think
        self.heard: dict[int, dict[int, float]] = {sid: {} for sid in sessions}
        self.replied: dict[tuple[int, int], float] = {}
        self.errors: list[str] = []
        self._lock = threading.Lock()
        self._ready = threading.Semaphore(0)

    def _listen(self, sid: int, base: str) -> None:
        hear_labels(base, sid, self.labels - 1, self._ready, self.heard[sid])

    def _label(self, sid: int, base: str) -> None:
        pause = random.Random(-sid)
        with httpx.Client(base_url=base, timeout=60,
                          headers={"Authorization": f"Bearer {self.token}"}) as c:
            for _ in range(self.labels):
                cur = c.get(f"/api/sessions/{sid}").json()["current_proposal"]
                while cur["safety"] == "checking":
                    time.sleep(0.25)
                    cur = c.get(f"/api/sessions/{sid}").json()["current_proposal"]
                r = c.post(f"/api/sessions/{sid}/proposals/{cur['n']}/label",
                           json={"success": cur["delta"] <= SUCCESS_UP_TO})
                with self._lock:
                    self.replied[(sid, cur["n"])] = time.perf_counter()
                if r.status_code != 200:
                    self.errors.append(f"{r.status_code}: {r.text[:200]}")
                    return
                time.sleep(pause.uniform(*self.think))

    def run(self) -> list[threading.Thread]:
        """Start listening (waits until every stream is open), then labelling."""
        n = len(self.bases)
        listeners = [threading.Thread(target=self._listen, args=(sid, self.bases[(i + 1) % n]),
                                      daemon=True) for i, sid in enumerate(self.sessions)]
        for t in listeners:
            t.start()
        for _ in self.sessions:
            self._ready.acquire(timeout=30)
        labellers = [threading.Thread(target=self._label, args=(sid, self.bases[i % n]))
                     for i, sid in enumerate(self.sessions)]
        for t in labellers:
            t.start()
        return labellers + listeners

    def delays_ms(self) -> list[float]:
        return [max(0.0, self.heard[sid][n] - t) * 1e3
                for (sid, n), t in self.replied.items() if n in self.heard[sid]]


def _demo():
    """The bench's demonstration: Pepper's 5 joints x 2000 samples at 100 Hz."""
    return kinesthetic_demo(n=2000, robot="pepper_left_arm", rate_hz=100.0, seed=1)


def psps_step(labels: int, repeats: int = 5) -> dict:
    """The exact PSPS step alone (``propose``), in this process, on the bench's
    demonstration and the δ sequence its clients' answers make: a label's own floor,
    which no server can go below. CPU [ms] a step, the best of ``repeats`` sessions."""
    from forkful.teaching.psps import PSPS

    demo = _demo()
    best = float("inf")
    for _ in range(repeats):
        run = PSPS(demo, DELTA0)
        run.current()  # the session's first proposal, made at its start, not by a label
        c0 = time.process_time()
        for _ in range(labels):
            run.label(run.proposals[-1].delta <= SUCCESS_UP_TO)
            run.current()  # the next proposal, as a label computes it
        best = min(best, (time.process_time() - c0) / labels * 1e3)
    return {"cpu_ms_per_step": best, "steps": labels, "demonstration": "5 x 2000, 100 Hz"}


def _sessions(base: str, token: str, count: int, labels: int, safety_check: str) -> list[int]:
    demo = _demo()
    with httpx.Client(base_url=base, headers={"Authorization": f"Bearer {token}"},
                      timeout=60) as c:
        demo_id = c.post("/api/demonstrations", json={
            "robot": "pepper_left_arm", "times": demo.times.tolist(),
            "positions": demo.positions.tolist(), "name": "bench 5x2000"}).json()["id"]
        return [c.post("/api/sessions", json={
            "demonstration_id": demo_id, "delta0": DELTA0, "max_iterations": labels + 1,
            "safety_check": safety_check}).json()["id"] for _ in range(count)]


def run_pass(name: str, deployment: Deployment, replicas: int, clients: int, labels: int,
             think: tuple[float, float], safety_check: str, watch_events: bool = False,
             tablet: bool = False) -> dict:
    """One pass on the first ``replicas`` replicas of the deployment (``tablet``: its
    clients label as the tablet page does, see ``client_group``)."""
    bases = deployment.bases[:replicas]
    sessions = _sessions(bases[0], deployment.token, clients, labels, safety_check)
    watch = None
    threads: list[threading.Thread] = []
    if watch_events and replicas > 1:
        watch = EventWatch(bases, deployment.token,
                           _sessions(bases[0], deployment.token, EVENT_SESSIONS, labels,
                                     safety_check), labels, think)
    time.sleep(1.0)  # the statistics of the set-up are flushed
    before = wal_bytes(deployment.url)
    api_cpu = cpu_seconds(deployment.api_pids[:replicas])
    loop_cpu = loop_cpu_seconds(deployment.api_pids[:replicas])
    worker_cpu = cpu_seconds(deployment.worker_pids)
    pg_cpu = cpu_seconds(postgres_pids())
    start_at = time.time() + 2.0
    if watch is not None:
        threads = watch.run()
    groups = [sessions[i::CLIENT_PROCESSES] for i in range(CLIENT_PROCESSES)]
    with multiprocessing.get_context("spawn").Pool(CLIENT_PROCESSES) as pool:
        results = pool.starmap(client_group, [(bases, deployment.token, g, labels, think,
                                               start_at, tablet) for g in groups if g])
    wall = time.time() - start_at  # from the moment every client may start
    for t in threads:
        t.join(60)
    api_cpu = cpu_seconds(deployment.api_pids[:replicas]) - api_cpu
    loop_cpu = loop_cpu_seconds(deployment.api_pids[:replicas]) - loop_cpu
    worker_cpu = cpu_seconds(deployment.worker_pids) - worker_cpu
    pg_cpu = cpu_seconds(postgres_pids()) - pg_cpu
    client_cpu = sum(r[4] for r in results)
    after = wal_bytes(deployment.url)
    latencies = [x for r in results for x in r[0]]
    server_ms = [x for r in results for x in r[1]]
    errors = [x for r in results for x in r[2]] + (watch.errors if watch else [])
    reply_bytes = [x for r in results for x in r[3]]
    if errors:
        raise SystemExit(f"{len(errors)} labels failed in the {name} pass, first: {errors[0]}")
    p99 = percentile(latencies, 0.99)
    # The replicas, workers and PostgreSQL served the watched sessions' labels too (and
    # their CPU is in the figures): a label's share counts every label of the pass.
    served = len(latencies) + (len(watch.replied) if watch else 0)
    out = {
        "name": name, "replicas": replicas, "clients": clients, "think_s": list(think),
        "safety_check": safety_check, "labels": len(latencies),
        "p50_ms": percentile(latencies, 0.50), "p95_ms": percentile(latencies, 0.95),
        "p99_ms": p99, "max_ms": max(latencies), "mean_ms": statistics.fmean(latencies),
        "server_p50_ms": percentile(server_ms, 0.50), "server_p99_ms": percentile(server_ms, 0.99),
        "labels_per_s": len(latencies) / wall, "label_reply_bytes": max(reply_bytes),
        # CPU of the replicas (and the workers: safety checks) per label, and per second
        # of the pass: labels per second per core = 1000 / api_cpu_ms_per_label.
        "labels_served": served,
        "api_cpu_ms_per_label": 1e3 * api_cpu / served,
        # ... of which the replicas' event loops (their main threads); the rest is their
        # event listeners, worker threads and children
        "api_loop_cpu_ms_per_label": 1e3 * loop_cpu / served,
        "worker_cpu_ms_per_label": 1e3 * worker_cpu / served,
        "postgres_cpu_ms_per_label": 1e3 * pg_cpu / served,
        "client_cpu_ms_per_label": 1e3 * client_cpu / len(latencies),  # (these clients')
        # Of the harness, not the server: a pause here delays every client of a process.
        "client_gc_pause_max_ms": max(r[5] for r in results),
        "api_cpu_share": api_cpu / wall,
    }
    if before is not None and after is not None:  # a label is one write transaction
        out["wal_bytes_per_label"] = (after - before) / served
    if watch is not None:
        delays = watch.delays_ms()
        out["events"] = {"heard": len(delays), "sent": len(watch.replied),
                         "p50_ms": percentile(delays, 0.5) if delays else None,
                         "p99_ms": percentile(delays, 0.99) if delays else None}
    return out


def fanout_pass(deployment: Deployment, streams: int, labels: int = 10) -> dict:
    """``streams`` SSE clients of one session on the last replica, its labels taken on
    the first: what each event costs that replica per stream, and how late the last
    stream hears it."""
    base_in, base_out = deployment.bases[0], deployment.bases[-1]
    (sid,) = _sessions(base_in, deployment.token, 1, labels, "off")
    heard: list[dict[int, float]] = [{} for _ in range(streams)]
    ready = threading.Semaphore(0)

    def listen(k: int) -> None:
        hear_labels(base_out, sid, labels - 1, ready, heard[k])

    threads = [threading.Thread(target=listen, args=(k,), daemon=True) for k in range(streams)]
    for t in threads:
        t.start()
    for _ in range(streams):
        ready.acquire(timeout=60)
    time.sleep(1.0)
    pid = deployment.api_pids[len(deployment.bases) - 1]
    cpu = cpu_seconds([pid])
    replied: dict[int, float] = {}
    with httpx.Client(base_url=base_in, timeout=60,
                      headers={"Authorization": f"Bearer {deployment.token}"}) as c:
        for n in range(labels):
            c.post(f"/api/sessions/{sid}/proposals/{n}/label", json={"success": True})
            replied[n] = time.perf_counter()
            time.sleep(0.3)
    for t in threads:
        t.join(30)
    cpu = cpu_seconds([pid]) - cpu
    last = [max(0.0, max(h[n] for h in heard if n in h) - replied[n]) * 1e3
            for n in replied if any(n in h for h in heard)]
    delivered = sum(len(h) for h in heard)
    return {"streams": streams, "events": labels, "delivered": delivered,
            "last_stream_p50_ms": percentile(last, 0.5),
            "last_stream_p99_ms": percentile(last, 0.99),
            "cpu_us_per_delivery": 1e6 * cpu / max(1, delivered),
            "replica_cpu_s": cpu}


def floor_pass(url: str, root: Path, clients: int, requests: int, paced_clients: int,
               think: tuple[float, float], paced_requests: int) -> dict:
    """The floor (``bench/floor_app.py``): a bare FastAPI POST writing one row to the same
    store, on uvicorn, closed loop from ``clients`` threads of ``requests`` POSTs each,
    then as many bare samples GETs (``samples_get``), then the POST again at the teaching
    pass's pace (``paced``): ``paced_clients`` clients of ``paced_requests`` POSTs each,
    thinking ``think`` [s] between them, as the teaching pass's clients do; last, on
    PostgreSQL, a label's two requests as a replica takes them on its event loop, a POST
    and a samples GET a round, at that pace (``paced_label``, None on SQLite). CPU a
    request (a round) of its server process and of PostgreSQL."""
    port = free_port()
    log = root / "floor.log"
    with log.open("wb") as out:
        proc = subprocess.Popen(
            [sys.executable, "-m", "uvicorn", "--app-dir", str(Path(__file__).parent),
             "floor_app:app_from_environment", "--factory", "--host", "127.0.0.1",
             "--port", str(port), "--log-level", "warning"],
            env={**os.environ, "FLOOR_DATABASE_URL": url}, stdout=out, stderr=out)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 60
        while True:
            if proc.poll() is not None or time.monotonic() > deadline:
                raise SystemExit(f"the floor app did not start: {log.read_text()[-2000:]}")
            with contextlib.suppress(httpx.HTTPError):
                if httpx.get(f"{base}/health", timeout=1).status_code == 200:
                    break
            time.sleep(0.1)
        errors: list[str] = []
        body = json.dumps({"success": True}).encode()

        def client(steps: list[tuple[str, str]], count: int, pause: tuple[float, float],
                   seed: int) -> None:
            """``count`` times the requests of ``steps`` (method, path), then a pause."""
            rng = random.Random(seed)
            c = LeanClient(base, "none")
            try:
                time.sleep(rng.uniform(0, pause[1]))  # spread over a pause, as the teachers
                for _ in range(count):
                    for method, path in steps:
                        status, _, reply = c.request(method, path,
                                                     body if method == "POST" else None)
                        if status != 200:
                            errors.append(f"{status} {reply[:200]!r}")
                        elif method == "GET":
                            assert len(parse_json(reply)["positions"]) == 2000
                    time.sleep(rng.uniform(*pause))
            finally:
                c.close()

        def measured(steps: list[tuple[str, str]], n_clients: int, count: int,
                     pause: tuple[float, float] = (0.0, 0.0)) -> dict[str, float]:
            """CPU a round of ``steps`` (``cpu_ms_per_request``: a round is one request
            when ``steps`` is one)."""
            for _ in range(2):  # warm: connections, statement caches, the first insert
                client(steps, requests, (0.0, 0.0), 0)
            cpu, pg = cpu_seconds([proc.pid]), cpu_seconds(postgres_pids())
            t0 = time.monotonic()
            threads = [threading.Thread(target=client, args=(steps, count, pause, k))
                       for k in range(n_clients)]
            for t in threads:
                t.start()
            for t in threads:
                t.join()
            wall = time.monotonic() - t0
            cpu, pg = cpu_seconds([proc.pid]) - cpu, cpu_seconds(postgres_pids()) - pg
            n = n_clients * count
            return {"requests": n, "requests_per_s": n / wall, "cpu_ms_per_request": 1e3 * cpu / n,
                    "postgres_cpu_ms_per_request": 1e3 * pg / n}

        post = measured([("POST", "/floor")], clients, requests)
        samples = measured([("GET", "/floor/samples")], clients, requests)
        paced = {"clients": paced_clients, "think_s": list(think),
                 **measured([("POST", "/floor")], paced_clients, paced_requests, think)}
        # A label's two requests laid bare, on the loop as a replica takes them, at the
        # teaching pass's pace: a round is a POST and a samples GET.
        paced_label = None if url.startswith("sqlite") else {
            "clients": paced_clients, "think_s": list(think),
            **measured([("POST", "/loop"), ("GET", "/loop/samples")], paced_clients,
                       paced_requests, think)}
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    if errors:
        raise SystemExit(f"{len(errors)} floor requests failed, first: {errors[0]}")
    return {**post, "samples_get": samples, "paced": paced, "paced_label": paced_label}


@contextlib.contextmanager
def store(database_url: str | None, root: Path) -> Iterator[str]:
    if database_url == "sqlite":
        yield f"sqlite:///{root / 'bench.db'}"
    elif database_url:
        yield database_url
    else:
        with postgres_server() as url:
            yield url


def run(replicas: int, clients: int, labels: int, database_url: str | None,
        think: tuple[float, float], safety_check: str, saturation_clients: int,
        fanout_streams: int) -> dict:
    with tempfile.TemporaryDirectory(prefix="forkful-bench-") as tmp, \
            store(database_url, Path(tmp)) as url:
        if url.startswith("sqlite") and replicas > 1:
            raise SystemExit("replicas share a PostgreSQL store: drop --database-url sqlite")
        deployment = Deployment(Path(tmp), url, replicas)
        try:
            passes = [run_pass("teaching", deployment, replicas, clients, labels, think,
                               safety_check, watch_events=True),
                      run_pass("tablet", deployment, replicas, clients, labels, think,
                               safety_check, tablet=True)]
            for n in sorted({1, replicas}):
                passes.append(run_pass("saturation", deployment, n, saturation_clients,
                                       labels, (0.0, 0.0), safety_check))
            fanout = fanout_pass(deployment, fanout_streams) if fanout_streams else None
            floor = floor_pass(url, Path(tmp), FLOOR_CLIENTS, FLOOR_REQUESTS, clients, think,
                               labels)
        finally:
            deployment.close()
    step = psps_step(labels)  # with nothing else running
    teaching = passes[0]
    saturation = {p["replicas"]: p["labels_per_s"] for p in passes if p["name"] == "saturation"}
    scaling = saturation[replicas] / saturation[1] if replicas > 1 else None
    event_p99 = teaching.get("events", {}).get("p99_ms")
    reply = max(p["label_reply_bytes"] for p in passes if p["name"] != "tablet")
    tablet = passes[1]  # the tablet's label: one request, its reply the samples too
    tablet_ms = {"replica": tablet["api_cpu_ms_per_label"],
                 "postgres": tablet["postgres_cpu_ms_per_label"]}
    # What a label costs, per part, in the teaching pass; against the bare POST's floor.
    cpu_ms = {"replica": teaching["api_cpu_ms_per_label"],
              "replica_loop": teaching["api_loop_cpu_ms_per_label"],
              "postgres": teaching["postgres_cpu_ms_per_label"],
              "clients": teaching["client_cpu_ms_per_label"],
              "workers": teaching["worker_cpu_ms_per_label"]}
    floor_ms = floor["cpu_ms_per_request"]
    ratio = cpu_ms["replica"] / floor_ms
    # The same POST at the teaching pass's pace: a request that arrives alone wakes the
    # server, its thread and PostgreSQL by itself, which a closed loop shares out.
    paced_ratio = cpu_ms["replica"] / floor["paced"]["cpu_ms_per_request"]
    # A label's own bare parts, not a goal: the bare POST, the bare samples GET (one 80 kB
    # row read, 10^4 floats rendered) and the PSPS step, each measured in this run.
    label_floor_ms = floor_ms + floor["samples_get"]["cpu_ms_per_request"] + \
        step["cpu_ms_per_step"]
    # The same bare parts at the teaching pace, the two requests on the loop as a
    # replica takes them: the least a label costs here, whatever else it does.
    paced_label = floor["paced_label"]
    paced_label_floor_ms = None if paced_label is None else \
        paced_label["cpu_ms_per_request"] + step["cpu_ms_per_step"]
    goals = {
        "teaching_p99": {"goal_ms": GOAL_P99_MS, "value_ms": teaching["p99_ms"],
                         "ratio": teaching["p99_ms"] / GOAL_P99_MS,
                         "met": teaching["p99_ms"] <= GOAL_P99_MS},
        "replica_cpu_per_label": {"goal_ms": GOAL_LABEL_CPU_MS, "value_ms": cpu_ms["replica"],
                                  "ratio": cpu_ms["replica"] / GOAL_LABEL_CPU_MS,
                                  "met": cpu_ms["replica"] <= GOAL_LABEL_CPU_MS},
        "ratio_to_floor": {"goal": GOAL_RATIO_TO_FLOOR, "value": ratio,
                           "ratio": ratio / GOAL_RATIO_TO_FLOOR,
                           "met": ratio <= GOAL_RATIO_TO_FLOOR},
        "ratio_to_paced_floor": {"goal": GOAL_RATIO_TO_FLOOR, "value": paced_ratio,
                                 "ratio": paced_ratio / GOAL_RATIO_TO_FLOOR,
                                 "met": paced_ratio <= GOAL_RATIO_TO_FLOOR},
        "cross_replica_event_p99": {
            "goal_ms": GOAL_EVENT_P99_MS, "value_ms": event_p99,
            "ratio": None if event_p99 is None else event_p99 / GOAL_EVENT_P99_MS,
            "met": None if event_p99 is None else event_p99 <= GOAL_EVENT_P99_MS},
        "label_reply": {"goal_bytes": GOAL_REPLY_BYTES, "value_bytes": reply,
                        "ratio": reply / GOAL_REPLY_BYTES, "met": reply <= GOAL_REPLY_BYTES},
    }
    return {"benchmark": "server", "database": "sqlite" if url.startswith("sqlite")
            else "postgresql", "replicas": replicas, "passes": passes,
            "cross_replica_event_p99_ms": event_p99, "label_reply_bytes": reply,
            "saturation_scaling": scaling, "goals": goals, "fanout": fanout,
            "cpu_ms_per_label": cpu_ms, "floor_ms_per_label": floor_ms,
            "ratio_to_floor": ratio, "floor": floor,
            "floor_paced_ms_per_label": floor["paced"]["cpu_ms_per_request"],
            "ratio_to_paced_floor": paced_ratio, "capacity": capacity(cpu_ms),
            "label_floor_ms": label_floor_ms, "label_floor_to_floor": label_floor_ms / floor_ms,
            "ratio_to_label_floor": cpu_ms["replica"] / label_floor_ms,
            "paced_label_floor_ms": paced_label_floor_ms,
            "ratio_to_paced_label_floor": None if paced_label_floor_ms is None
            else cpu_ms["replica"] / paced_label_floor_ms,
            "psps_step_ms": step["cpu_ms_per_step"], "psps_step": step,
            "tablet_cpu_ms_per_label": tablet_ms,
            "tablet_to_teaching": tablet_ms["replica"] / cpu_ms["replica"],
            "cpus": os.cpu_count()}


def capacity(cpu_ms: dict[str, float]) -> dict:
    """The capacity model (a projection from the measured CPU a label, not a measurement):
    labels/s a replica core serves and a PostgreSQL core serves, and what a machine of 4,
    8 or 16 cores running both would serve with its cores shared in that proportion,
    clients and safety workers elsewhere."""
    replica, postgres = cpu_ms["replica"], cpu_ms["postgres"]
    per_label = replica + postgres  # [ms of CPU] a label costs the machine
    return {"labels_per_s_per_replica_core": 1e3 / replica,
            "labels_per_s_per_postgres_core": 1e3 / postgres,
            "machines": {str(cores): {"labels_per_s": cores * 1e3 / per_label,
                                      "replica_cores": cores * replica / per_label,
                                      "postgres_cores": cores * postgres / per_label}
                         for cores in (4, 8, 16)}}


def _think(text: str) -> tuple[float, float]:
    lo, _, hi = text.partition(":")
    return float(lo), float(hi or lo)


def profile(clients: int, labels: int, think: tuple[float, float]) -> dict:
    """The teaching pass alone (two replicas, safety off) with the CPU-time profiler in
    each replica: its samples by a label's part (``bench/label_profile.py``)."""
    with tempfile.TemporaryDirectory(prefix="forkful-profile-") as tmp, \
            postgres_server() as url:
        folder = Path(tmp) / "profiles"
        folder.mkdir()
        path = os.pathsep.join(filter(None, [str(label_profile.PROFILER),
                                             os.environ.get("PYTHONPATH")]))
        deployment = Deployment(Path(tmp), url, 2, env={
            "FORKFUL_CPU_PROFILE": str(folder), "PYTHONPATH": path})
        try:
            teaching = run_pass("teaching", deployment, 2, clients, labels, think, "off",
                                watch_events=True)
        finally:
            deployment.close()
        out = label_profile.shares(sorted(folder.glob("prof-*.txt")))
    return {"benchmark": "label_profile", **out,
            "cpu_ms_per_label": teaching["api_cpu_ms_per_label"],
            "labels": teaching["labels"], "clients": clients}


def _print_profile(out: dict) -> None:
    ms = out["cpu_ms_per_label"]
    print(f"a label's replica CPU by part: {out['samples']} samples, {out['labels']} labels, "
          f"{ms:.2f} ms a label with the profiler on")
    print(f"{'part':<80} {'share':>6} {'ms':>6}")
    for name, share in out["parts"].items():
        print(f"{name:<80} {100 * share:5.1f}% {share * ms:6.2f}")
    print("functions with the most samples under them:")
    for row in out["top"][:15]:
        print(f"  {100 * row['share']:5.1f}%  {row['function']}")


def main(argv: list[str] | None = None) -> int:
    end_cleanly_on_signals()  # whatever ends the run, what it started is stopped
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print machine-readable figures")
    parser.add_argument("--replicas", type=int, default=2, help="forkful serve processes (2)")
    parser.add_argument("--clients", type=int, default=100, help="teaching-pass clients (100)")
    parser.add_argument("--saturation-clients", type=int, default=20,
                        help="closed-loop clients of the saturation passes (20)")
    parser.add_argument("--labels", type=int, default=15, help="labels per client")
    parser.add_argument("--fanout", type=int, default=200,
                        help="SSE streams of the fan-out pass (200; 0 skips it)")
    parser.add_argument("--think", type=_think, default=(0.5, 1.5),
                        help="pause between a client's labels, MIN:MAX seconds (0.5:1.5)")
    parser.add_argument("--database-url", default=None,
                        help="default: a throwaway PostgreSQL; 'sqlite' for a fresh file")
    parser.add_argument("--safety-check", choices=("auto", "warn", "off"), default="auto",
                        help="the sessions' simulation check (auto, the default, checks "
                             "every proposal on the workers)")
    parser.add_argument("--profile", action="store_true",
                        help="only the teaching pass (2 replicas, safety off), profiled: a "
                             "label's replica CPU by part (bench/label_profile.py)")
    args = parser.parse_args(argv)
    if args.replicas < 1 or args.clients < 1 or args.labels < 2:
        raise SystemExit("--replicas and --clients must be at least 1, --labels at least 2")
    if args.profile:
        found = profile(args.clients, args.labels, args.think)
        if args.json:
            print(json.dumps(found, indent=2))
        else:
            _print_profile(found)
        return 0
    out = run(args.replicas, args.clients, args.labels, args.database_url, args.think,
              args.safety_check, args.saturation_clients, args.fanout)
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"label -> next proposal: 5 joints x 2000 samples, {out['database']}, "
          f"{args.replicas} replica(s), safety check {args.safety_check}, {out['cpus']} cores")
    head = (f"{'pass':<11} {'replicas':>8} {'clients':>7} {'p50 ms':>8} {'p95 ms':>8} "
            f"{'p99 ms':>8} {'max ms':>8} {'server p99':>11} {'labels/s':>9}")
    print(head)
    print("-" * len(head))
    for r in out["passes"]:
        print(f"{r['name']:<11} {r['replicas']:>8} {r['clients']:>7} {r['p50_ms']:>8.1f} "
              f"{r['p95_ms']:>8.1f} {r['p99_ms']:>8.1f} {r['max_ms']:>8.1f} "
              f"{r['server_p99_ms']:>11.1f} {r['labels_per_s']:>9.1f}")
    for r in out["passes"]:
        wal = r.get("wal_bytes_per_label")
        print(f"{r['name']} x{r['replicas']}: CPU a label: replicas {r['api_cpu_ms_per_label']:.1f}"
              f" ms ({1e3 / r['api_cpu_ms_per_label']:.0f} labels/s a core; their event loops "
              f"{r['api_loop_cpu_ms_per_label']:.1f}), PostgreSQL "
              f"{r['postgres_cpu_ms_per_label']:.1f}, workers {r['worker_cpu_ms_per_label']:.1f}, "
              f"clients {r['client_cpu_ms_per_label']:.1f} ms"
              + ("" if wal is None else f"; {wal / 1e3:.1f} kB of WAL a label")
              + f"; the clients' longest collector pause {r['client_gc_pause_max_ms']:.1f} ms")
    fl = out["floor"]
    c = out["cpu_ms_per_label"]
    print(f"teaching pass, CPU a label: replica {c['replica']:.2f} ms, PostgreSQL "
          f"{c['postgres']:.2f}, clients {c['clients']:.2f}, workers {c['workers']:.2f}; "
          f"floor (a bare FastAPI POST writing one row, {fl['requests']} in this run): "
          f"{out['floor_ms_per_label']:.2f} ms server, {fl['postgres_cpu_ms_per_request']:.2f} "
          f"ms PostgreSQL; replica / floor = {out['ratio_to_floor']:.2f}")
    pf = fl["paced"]
    print(f"the floor at the teaching pace ({pf['clients']} clients thinking "
          f"{pf['think_s'][0]:g}-{pf['think_s'][1]:g} s, {pf['requests_per_s']:.0f} POSTs/s): "
          f"{out['floor_paced_ms_per_label']:.2f} ms server, "
          f"{out['floor_paced_ms_per_label'] / out['floor_ms_per_label']:.2f}x the closed "
          f"loop's; replica / paced floor = {out['ratio_to_paced_floor']:.2f}")
    print(f"a label's bare parts: the POST {out['floor_ms_per_label']:.2f} + a bare samples GET "
          f"{fl['samples_get']['cpu_ms_per_request']:.2f} + the PSPS step "
          f"{out['psps_step_ms']:.2f} = {out['label_floor_ms']:.2f} ms, "
          f"{out['label_floor_to_floor']:.2f}x the floor; replica / them = "
          f"{out['ratio_to_label_floor']:.2f}")
    if (pl := fl["paced_label"]) is not None:
        print(f"the same bare parts at the teaching pace, the two requests on the loop as a "
              f"replica takes them: {pl['cpu_ms_per_request']:.2f} + the PSPS step "
              f"{out['psps_step_ms']:.2f} = {out['paced_label_floor_ms']:.2f} ms, the least "
              f"a label costs here ({out['paced_label_floor_ms'] / GOAL_LABEL_CPU_MS:.2f}x "
              f"the {GOAL_LABEL_CPU_MS:g} ms goal); replica / them = "
              f"{out['ratio_to_paced_label_floor']:.2f}")
    t = out["tablet_cpu_ms_per_label"]
    print(f"the tablet's label (one POST, samples=inline): replica {t['replica']:.2f} ms, "
          f"PostgreSQL {t['postgres']:.2f}; {out['tablet_to_teaching']:.2f}x the teaching "
          f"pass's label (a POST and a samples GET)")
    print(f"the PSPS step alone (the next proposal, in one process): "
          f"{out['psps_step_ms']:.2f} ms a label; the replica's label beyond it: "
          f"{c['replica'] - out['psps_step_ms']:.2f} ms")
    cap = out["capacity"]
    print(f"capacity (a projection): {cap['labels_per_s_per_replica_core']:.0f} labels/s a "
          f"replica core, {cap['labels_per_s_per_postgres_core']:.0f} a PostgreSQL core; "
          + ", ".join(f"{k} cores {m['labels_per_s']:.0f} labels/s" for k, m in
                      cap["machines"].items()))
    if out["fanout"]:
        f = out["fanout"]
        print(f"fan-out: {f['streams']} streams x {f['events']} labels, "
              f"{f['cpu_us_per_delivery']:.0f} µs of replica CPU a delivery, the last stream "
              f"hears a label p50 {f['last_stream_p50_ms']:.1f} / p99 "
              f"{f['last_stream_p99_ms']:.1f} ms after its reply")
    print()
    print(f"{'goal':<26} {'goal':>10} {'measured':>10} {'ratio':>7}  met")
    for name, g in out["goals"].items():
        goal = next(v for k, v in g.items() if k.startswith("goal"))
        value = next(v for k, v in g.items() if k.startswith("value"))
        show = "-" if value is None else f"{value:.3g}"
        ratio = "-" if g["ratio"] is None else f"{g['ratio']:.2f}"
        met = "-" if g["met"] is None else ("yes" if g["met"] else "NO")
        print(f"{name:<26} {goal:>10g} {show:>10} {ratio:>7}  {met}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
