"""The smoothing benchmark runs and its two methods agree (timing is not asserted here)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "bench" / "smoothing.py"


def test_benchmark_json_reports_both_cases_with_equal_curves() -> None:
    out = subprocess.run([sys.executable, str(BENCH), "--json", "--repeats", "3"],
                         capture_output=True, text=True, timeout=300, check=True)
    data = json.loads(out.stdout)
    assert [c["n"] for c in data["cases"]] == [2000, 544]
    for case in data["cases"]:
        assert case["max_curve_difference"] <= 1e-6
        assert case["distance_rel_error"] <= 1e-6
        assert case["ratio"] > 0
