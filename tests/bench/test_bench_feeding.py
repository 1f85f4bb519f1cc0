"""The feeding benchmark runs and reports what it measures (timing is not asserted here)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "bench" / "feeding.py"


def test_benchmark_json_reports_the_tracker_and_the_ablation() -> None:
    out = subprocess.run([sys.executable, str(BENCH), "--json", "--cycles", "300"],
                         capture_output=True, text=True, timeout=300, check=True)
    data = json.loads(out.stdout)
    assert [r["robot"] for r in data["tracker"]] == ["ur5", "niryo_one", "kinova_mico"]
    for r in data["tracker"]:
        assert r["cycles_solved"] == 300  # every cycle did the full step
        assert r["cycles_per_s"] > 0 and r["ratio"] > 0
        assert r["tracking_error_mm_p95"] < 5.0
    assert data["ablation"]["bites"] == 480 and data["ablation"]["scoops"] >= 480
