"""The STOP-beside-heavy-work benchmark runs and reports what it measures (its timing is
the benchmark's figure, not asserted here)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "bench" / "stop_beside_heavy.py"


def test_benchmark_json_reports_stop_beside_the_worst_request() -> None:
    out = subprocess.run([sys.executable, str(BENCH), "--json", "--runs", "1", "--stops",
                          "5", "--image", "grey"], capture_output=True, text=True,
                         timeout=900, check=True)
    data = json.loads(out.stdout)
    (run,) = data["runs"]
    assert run["heavy_requests"] >= 1 and run["heavy_ok"] >= 1  # the heavy work ran
    for key in ("stop_quiet_p99_ms", "stop_beside_p99_ms", "health_beside_p99_ms"):
        assert run[key] > 0 and data["summary"][key]["min"] == run[key]
    assert data["goal_ms"] == 100.0
    assert 0 < run["peak_rss_mb"] < data["worker_memory_mb"] * 2
