"""Benchmark: STOP and health beside the worst perception request a token may send.

    python bench/stop_beside_heavy.py [--json] [--runs 3] [--stops 100] [--image colours]

Starts ``forkful serve`` on a fresh store. Two clients keep sending the heaviest
``POST /api/perception/detect`` allowed (a 5000 × 5000 camera image and a 2236 × 2236
sample, 30 Mpx together, the per-request bound; with ``--image colours``, the default,
both hold 16.6 million distinct colours in an 85 KB PNG, which the segmentation must
label one by one, and with ``--image grey`` one colour), while a third presses STOP
(``POST /api/stop``) and reads ``/api/health`` ``--stops`` times, 50 ms apart. The same
STOPs on the quiet server are the in-run baseline. The peak resident memory of the
server and its worker processes is read at the end, beside the bound of one worker
(``FORKFUL_WORKER_MEMORY_MB``, 3072 MiB of address space).

Goal (issue 31, finding 3): STOP and health within 100 ms at the 99th percentile while
any allowed request runs. The issue measured STOP answering after up to 46.1 s beside
three 25 Mpx images, when the segmentation held the server's GIL. Printed: a table, or
with ``--json`` the figures; each figure's min, median and max over ``--runs`` go in
``bench/README.md``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from server_process import (  # noqa: E402  (the tests' own)
    LiveServer,
    end_cleanly_on_signals,
    family_peak_rss_mb,
)

GOAL_MS = 100.0  # [ms] STOP's p99 beside heavy work
ISSUE_MS = 46_100.0  # [ms] STOP's worst beside three 25 Mpx images, as the issue measured
WORKER_MEMORY_MB = 3072.0  # [MiB] one worker's bound (the server's default)


def _png(side: int, value: int | None) -> bytes:
    """A side × side PNG of one grey ``value``, or (None) of as many colours as fit."""
    if value is None:
        y, x = np.mgrid[0:side, 0:side].astype(np.int32)
        image = np.stack([x & 255, y & 255, ((x >> 8) + (y >> 8) * 20) & 255], -1)
    else:
        image = np.full((side, side, 3), value)
    ok, data = cv2.imencode(".png", image.astype(np.uint8), [cv2.IMWRITE_PNG_COMPRESSION, 9])
    assert ok
    return data.tobytes()


def _worst_request(image: str) -> list[tuple[str, tuple[str, bytes]]]:
    grey = image == "grey"
    return [("image", ("camera.png", _png(5000, 128 if grey else None))),
            ("sample_a", ("sample.png", _png(2236, 90 if grey else None))),
            ("background", ("table.png", _png(4, 200)))]


def _p(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else float("nan")


def _stops(live: LiveServer, n: int) -> tuple[list[float], list[float]]:
    """``n`` STOPs and health reads [ms], 50 ms apart."""
    stop_ms, health_ms = [], []
    with live.admin() as admin, live.client() as anyone:
        for _ in range(n):
            t0 = time.perf_counter()
            assert admin.post("/api/stop", json={"emergency": False}).status_code == 200
            stop_ms.append((time.perf_counter() - t0) * 1000)
            t0 = time.perf_counter()
            assert anyone.get("/api/health").status_code == 200
            health_ms.append((time.perf_counter() - t0) * 1000)
            time.sleep(0.05)
    return stop_ms, health_ms


def run_once(stops: int, image: str) -> dict[str, float]:
    files = _worst_request(image)
    with tempfile.TemporaryDirectory() as folder:
        live = LiveServer(Path(folder) / "data").start()
        try:
            quiet, _ = _stops(live, stops)
            done = threading.Event()
            answers: list[int] = []

            def heavy() -> None:
                with live.admin() as admin:
                    admin.timeout = 600
                    while not done.is_set():
                        answers.append(admin.post("/api/perception/detect",
                                                  files=files).status_code)

            workers = [threading.Thread(target=heavy) for _ in range(2)]
            for w in workers:
                w.start()
            while not answers:  # a heavy request has run through at least once
                time.sleep(0.1)
            beside, health = _stops(live, stops)
            done.set()
            for w in workers:
                w.join()
            peak_mb = family_peak_rss_mb(live.proc.pid)
        finally:
            live.stop()
    return {"stop_quiet_p99_ms": _p(quiet, 99), "stop_beside_p50_ms": _p(beside, 50),
            "stop_beside_p99_ms": _p(beside, 99), "stop_beside_max_ms": max(beside),
            "health_beside_p99_ms": _p(health, 99),
            "heavy_requests": len(answers), "heavy_ok": answers.count(200),
            "ratio_to_goal": _p(beside, 99) / GOAL_MS,
            "ratio_to_issue": max(beside) / ISSUE_MS,
            "peak_rss_mb": peak_mb, "peak_rss_to_worker_bound": peak_mb / WORKER_MEMORY_MB}


def main() -> int:
    end_cleanly_on_signals()  # whatever ends the run, the server it started is stopped
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    parser.add_argument("--runs", type=int, default=3, help="runs (3)")
    parser.add_argument("--stops", type=int, default=100, help="STOPs a phase (100)")
    parser.add_argument("--image", choices=("colours", "grey"), default="colours",
                        help="the images' content: as many colours as fit (the worst, "
                             "default) or one grey")
    args = parser.parse_args()
    runs = [run_once(args.stops, args.image) for _ in range(args.runs)]
    summary = {k: {"min": min(r[k] for r in runs),
                   "median": statistics.median(r[k] for r in runs),
                   "max": max(r[k] for r in runs)} for k in runs[0]}
    if args.json:
        print(json.dumps({"goal_ms": GOAL_MS, "issue_ms": ISSUE_MS, "image": args.image,
                          "worker_memory_mb": WORKER_MEMORY_MB, "runs": runs,
                          "summary": summary}, indent=2))
        return 0
    print(f"STOP beside the worst allowed perception request ({args.image}, {args.runs} "
          f"runs, {args.stops} STOPs a phase)")
    print(f"{'figure':<24} {'min':>10} {'median':>10} {'max':>10}")
    for k, s in summary.items():
        print(f"{k:<24} {s['min']:>10.2f} {s['median']:>10.2f} {s['max']:>10.2f}")
    p99 = summary["stop_beside_p99_ms"]["median"]
    print(f"goal: STOP p99 <= {GOAL_MS:g} ms: {'met' if p99 <= GOAL_MS else 'not met'} "
          f"({p99:.1f} ms, {p99 / GOAL_MS:.2f} of it)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
