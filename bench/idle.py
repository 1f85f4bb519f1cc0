"""Benchmark: what an idle ``forkful serve`` costs, with the studio on and nobody watching.

    python bench/idle.py [--json] [--seconds 10] [--runs 3]

Starts ``forkful serve`` (studio on) on a fresh store, waits for it, then measures the
CPU time the server process (and its children: the safety worker) uses over
``--seconds`` of wall time, as a share of one core. Two cases, in the same run:

- **idle**: no client at all. Goal ≈ 0 %: nothing polls while nobody watches.
- **watched**: one studio client connected (a headless Chromium on ``/studio/``), which
  is what every idle minute cost before (the studio's loops ran for nobody); it is the
  in-run baseline. The issue measured 17 % of a core for the old idle server.

The ratio is idle / watched. Each case runs ``--runs`` times; min, median and max go
in ``bench/README.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]
FORKFUL = Path(sys.executable).with_name("forkful")
ISSUE_BASELINE = 0.17  # [share of a core] the old idle server, as the issue measured it
TICKS = os.sysconf("SC_CLK_TCK")


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _cpu_s(pid: int) -> float:
    """User + system CPU [s] of ``pid`` and its children, alive or reaped."""
    total = 0.0
    todo = [pid]
    while todo:
        p = todo.pop()
        try:
            fields = Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()
            total += sum(int(x) for x in fields[11:15]) / TICKS  # utime stime cutime cstime
            children = Path(f"/proc/{p}/task/{p}/children").read_text().split()
        except (FileNotFoundError, ProcessLookupError):
            continue
        todo += [int(c) for c in children]
    return total


def _serve(data: Path) -> tuple[subprocess.Popen[bytes], str]:
    port, viser_port = _port(), _port()
    exe = str(FORKFUL) if FORKFUL.is_file() else "forkful"
    proc = subprocess.Popen([exe, "serve", "--data-dir", str(data), "--port", str(port),
                             "--viser-port", str(viser_port), "--log-level", "warning"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    base = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"{base}/api/health", timeout=1).status_code == 200:
                return proc, base
        except httpx.HTTPError:
            time.sleep(0.2)
    proc.kill()
    raise RuntimeError("forkful serve did not start")


def _measure(pid: int, seconds: float) -> float:
    before, t0 = _cpu_s(pid), time.monotonic()
    time.sleep(seconds)
    return (_cpu_s(pid) - before) / (time.monotonic() - t0)


def run(seconds: float, runs: int) -> dict[str, object]:
    from playwright.sync_api import sync_playwright

    idle, watched = [], []
    for _ in range(runs):
        data = Path(tempfile.mkdtemp(prefix="forkful-idle-"))
        proc, base = _serve(data)
        try:
            time.sleep(3.0)  # start-up work (the first safety check) settles
            idle.append(_measure(proc.pid, seconds))
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path="/usr/bin/chromium",
                                            args=["--no-sandbox", "--headless",
                                                  "--disable-gpu"])
                page = browser.new_page()
                page.goto(f"{base}/studio/")
                page.wait_for_selector("canvas", timeout=60000)
                time.sleep(2.0)
                watched.append(_measure(proc.pid, seconds))
                browser.close()
        finally:
            proc.terminate()
            proc.wait(timeout=20)
            shutil.rmtree(data, ignore_errors=True)
    med_idle, med_watched = statistics.median(idle), statistics.median(watched)
    return {"seconds": seconds, "runs": runs,
            "idle_core_share": {"min": min(idle), "median": med_idle, "max": max(idle),
                                "runs": idle},
            "watched_core_share": {"min": min(watched), "median": med_watched,
                                   "max": max(watched), "runs": watched},
            "ratio": med_idle / med_watched if med_watched > 0 else None,
            "vs_issue_baseline": med_idle / ISSUE_BASELINE}


def main() -> int:
    signal.signal(signal.SIGTERM, lambda signum, _f: sys.exit(128 + signum))  # cleanup runs
    signal.signal(signal.SIGHUP, lambda signum, _f: sys.exit(128 + signum))
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    out = run(args.seconds, args.runs)
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"{'case':<10} {'min':>7} {'median':>7} {'max':>7}   (share of one core, "
          f"{args.runs} runs of {args.seconds:g} s)")
    for case in ("idle", "watched"):
        d = out[f"{case}_core_share"]
        assert isinstance(d, dict)
        print(f"{case:<10} {d['min']:>7.1%} {d['median']:>7.1%} {d['max']:>7.1%}")
    print(f"idle / watched = {out['ratio']:.3f}; idle / the issue's 17 % = "
          f"{out['vs_issue_baseline']:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
