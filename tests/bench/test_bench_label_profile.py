"""bench/label_profile.py and its CPU-time profiler (issue 33, ``bench/server.py
--profile``): the replicas' samples, sorted into a label's parts."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "bench"


def _module():
    spec = importlib.util.spec_from_file_location("bench_label_profile",
                                                  BENCH / "label_profile.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _profiled(folder: Path, *argv: str) -> None:
    """A Python process with the profiler on its path that spends 0.3 s of CPU in
    ``burn``, with ``argv`` as its arguments."""
    code = ("import time\ndef burn():\n    t = time.process_time()\n"
            "    while time.process_time() - t < 0.3: pass\nburn()\n")
    subprocess.run([sys.executable, "-c", code, *argv], check=True, timeout=60, env={
        **os.environ, "PYTHONPATH": str(BENCH / "cpu_profiler"),
        "FORKFUL_CPU_PROFILE": str(folder)})


def test_the_profiler_samples_a_serving_process_by_its_cpu(tmp_path: Path) -> None:
    """A ``serve`` process writes its stacks at exit, each with its count of CPU ticks:
    0.3 s spent in ``burn`` gives it samples; any other process writes nothing."""
    _profiled(tmp_path, "serve")
    (written,) = tmp_path.glob("prof-*.txt")
    counts = {line.rpartition(" ")[0]: int(line.rpartition(" ")[2])
              for line in written.read_text().splitlines()}
    burned = sum(c for stack, c in counts.items() if stack.endswith(";burn (<string>:2)"))
    assert burned >= 10, counts  # 0.3 s of CPU: ticks of at most 10 ms each
    (tmp_path / "other").mkdir()
    _profiled(tmp_path / "other", "worker")
    assert not list((tmp_path / "other").iterdir())


def test_a_sample_goes_to_the_first_part_it_fits() -> None:
    profile = _module()
    label = ["run (asyncio/runners.py:86)", "_label (forkful/server/services/loop_teaching.py:91)"]
    step = [*label, "_label_plan (x:1)", "propose (forkful/teaching/psps.py:171)"]
    statement = [*label, "all_async (forkful/server/storage/driver_statement.py:106)"]
    samples = ["run (asyncio/runners.py:86)", "run_asgi (uvicorn:1)", "_plain_samples (p:1)"]
    assert profile.part_of(step) == "the PSPS step"
    assert profile.part_of(statement).startswith("the label's statements")
    assert profile.part_of([*label, "_view (x:1)"]).startswith("the rest of the label")
    assert profile.part_of([*samples, "json (forkful/server/api/samples_cache.py:43)"]
                           ) == "the samples GET: its JSON"
    assert profile.part_of(samples) == "the samples GET: the rest"
    assert profile.part_of(["run (asyncio/runners.py:86)", "run_asgi (uvicorn:1)"]
                           ).startswith("the ASGI stack")
    assert profile.part_of(["run (asyncio/runners.py:86)"]) == profile.LOOP_OWN
    assert profile.part_of(["run (asyncio/runners.py:86)", "wakeup (psycopg:1)"]
                           ) == profile.REST


def test_the_shares_count_only_the_replicas_serving(tmp_path: Path) -> None:
    profile = _module()
    serving = "main (m:1);asyncio_run (uvicorn/_compat.py:21);run (asyncio/runners.py:86)"
    (tmp_path / "prof-1.txt").write_text(
        f"{serving};_label (forkful/server/services/loop_teaching.py:91) 3\n"
        f"{serving} 1\nmain (m:1);_find_and_load (<frozen importlib>:1) 50\n")
    out = profile.shares([tmp_path / "prof-1.txt"])
    assert out["samples"] == 4  # start-up's imports left out
    assert out["parts"]["the rest of the label on the loop (search state, rows, session, "
                        "answer)"] == 0.75
    assert out["parts"][profile.LOOP_OWN] == 0.25
    assert abs(sum(out["parts"].values()) - 1) < 1e-12


def test_a_frame_is_named_as_the_parts_name_it() -> None:
    """A frame is named by its function and its path from the standard library, its
    package or the repository, as :data:`PARTS` and the loop's own rule name them."""
    import asyncio.runners

    spec = importlib.util.spec_from_file_location(
        "bench_cpu_profiler", BENCH / "cpu_profiler" / "sitecustomize.py")
    assert spec is not None and spec.loader is not None
    profiler = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(profiler)  # (no FORKFUL_CPU_PROFILE: it starts nothing)
    from forkful.teaching import psps

    run = asyncio.runners.run.__code__
    assert profiler._name(run) == f"run (asyncio/runners.py:{run.co_firstlineno})"
    assert profiler._name(psps.propose.__code__).startswith("propose (forkful/teaching/psps.py:")
    assert _module().part_of([profiler._name(run)]) == _module().LOOP_OWN


def test_the_profiled_teaching_pass_sorts_real_replicas_samples() -> None:
    """``bench/server.py --profile`` end to end, small: two profiled replicas serve a
    teaching pass, and their samples fall into a label's parts, the PSPS step among them."""
    import json

    run = subprocess.run(
        [sys.executable, str(BENCH / "server.py"), "--profile", "--json", "--clients", "4",
         "--labels", "3", "--think", "0.01:0.02"],
        capture_output=True, text=True, timeout=300, check=False)
    assert run.returncode == 0, run.stderr[-3000:]
    out = json.loads(run.stdout)
    assert out["labels"] == 12 and out["samples"] > 0 and out["cpu_ms_per_label"] > 0
    assert abs(sum(out["parts"].values()) - 1) < 1e-9
    assert out["parts"]["the PSPS step"] > 0
