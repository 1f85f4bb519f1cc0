"""Benchmark: what an idle ``forkful serve`` and an idle studio tab cost.

    python bench/idle.py [--json] [--seconds 10] [--runs 3]

Starts ``forkful serve`` (studio on) on a fresh store, waits for it, then measures the
CPU time the server process (and its children: the safety worker) uses over
``--seconds`` of wall time, as a share of one core. Two cases, in the same run:

- **idle**: no client at all. Goal ≈ 0 %: nothing polls while nobody watches.
- **watched**: one studio client connected (a headless Chromium on ``/studio/``), which
  is what every idle minute cost before (the studio's loops ran for nobody); it is the
  in-run baseline. The issue measured 17 % of a core for the old idle server.

The ratio is idle / watched. Then the browser's side (issue 33: "an idle tab costs what
a closed one does, within 3 % of a core"), in the same browser and run:

- **closed tab**: the browser on ``about:blank`` (while the server is measured idle);
- **tab, replay playing**: the studio open, its replay streaming (frames drawn per second);
- **tab, idle**: the replay paused, nothing moving.

The tab's CPU is that of Chromium's renderer and browser processes, what the tablet's CPU
pays; ``studio_tab_cpu_pct`` is the idle tab's less the closed tab's. Chromium's GPU
process is reported apart (``studio_tab_software_gl_pct``): here, without a GPU, it draws
WebGL in software (SwiftShader), work a tablet's GPU does. Frames are counted as clears of
the page's own framebuffer (shadow-map passes excluded).

Each case runs ``--runs`` times; min, median and max go in ``bench/README.md``.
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
TAB_BASELINE_PCT = 12.5  # [% of a core] one open studio tab, as issue 32 measured it
TAB_GOAL_PCT = 3.0  # [% of a core] issue 33's goal for an idle tab, over a closed one
#: Counts the frames the page draws: clears of the default framebuffer (not shadow maps).
COUNT_FRAMES = """for (const C of [WebGL2RenderingContext, WebGLRenderingContext]) {
  const clear = C.prototype.clear;
  C.prototype.clear = function (...a) {
    if (this.getParameter(this.FRAMEBUFFER_BINDING) === null)
      window.__frames = (window.__frames || 0) + 1;
    return clear.apply(this, a);
  };
}"""
TICKS = os.sysconf("SC_CLK_TCK")


def _ports(n: int) -> list[int]:
    """``n`` distinct free loopback ports (held open together while they are picked)."""
    sockets = [socket.socket() for _ in range(n)]
    try:
        for s in sockets:
            s.bind(("127.0.0.1", 0))
        return [int(s.getsockname()[1]) for s in sockets]
    finally:
        for s in sockets:
            s.close()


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
    port, viser_port = _ports(2)
    exe = str(FORKFUL) if FORKFUL.is_file() else "forkful"
    log = data.parent / f"{data.name}.log"
    with log.open("wb") as out:
        proc = subprocess.Popen([exe, "serve", "--data-dir", str(data), "--port", str(port),
                                 "--viser-port", str(viser_port), "--log-level", "warning"],
                                stdout=out, stderr=subprocess.STDOUT)
    base = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"forkful serve exited ({proc.returncode}): "
                               f"{log.read_text()[-2000:]}")
        try:
            if httpx.get(f"{base}/api/health", timeout=1).status_code == 200:
                return proc, base
        except httpx.HTTPError:
            time.sleep(0.2)
    proc.kill()
    raise RuntimeError(f"forkful serve did not start in 90 s: {log.read_text()[-2000:]}")


def _measure(pid: int, seconds: float) -> float:
    before, t0 = _cpu_s(pid), time.monotonic()
    time.sleep(seconds)
    return (_cpu_s(pid) - before) / (time.monotonic() - t0)


def _chromium_cpu_s() -> dict[str, float]:
    """CPU [s] of this machine's Chromium processes by kind: ``tab`` (renderer and browser
    processes) and ``gpu`` (the GPU process: software WebGL here)."""
    out = {"tab": 0.0, "gpu": 0.0}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            if (entry / "comm").read_text().strip() != "chromium":  # not its crash handler
                continue
            command = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except (FileNotFoundError, ProcessLookupError, PermissionError):
            continue
        cpu = (int(fields[11]) + int(fields[12])) / TICKS
        out["gpu" if "--type=gpu-process" in command else "tab"] += cpu
    return out


def _measure_tab(page, seconds: float) -> dict[str, float]:
    """The browser's CPU [% of a core] by kind and its frames/s over ``seconds``."""
    before, frames, t0 = _chromium_cpu_s(), page.evaluate("window.__frames || 0"), time.monotonic()
    page.wait_for_timeout(seconds * 1000)
    after, wall = _chromium_cpu_s(), time.monotonic() - t0
    return {"tab_pct": 100 * (after["tab"] - before["tab"]) / wall,
            "gpu_pct": 100 * (after["gpu"] - before["gpu"]) / wall,
            "frames_per_s": (page.evaluate("window.__frames || 0") - frames) / wall}


def _summary(values: list[float]) -> dict[str, object]:
    return {"min": min(values), "median": statistics.median(values), "max": max(values),
            "runs": values}


def run(seconds: float, runs: int) -> dict[str, object]:
    from playwright.sync_api import sync_playwright

    idle, watched = [], []
    tabs: dict[str, list[dict[str, float]]] = {"closed": [], "playing": [], "idle": []}
    for _ in range(runs):
        data = Path(tempfile.mkdtemp(prefix="forkful-idle-"))
        proc, base = _serve(data)
        try:
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path="/usr/bin/chromium",
                                            args=["--no-sandbox", "--headless",
                                                  "--disable-gpu"])
                page = browser.new_page(viewport={"width": 1200, "height": 900})
                page.add_init_script(COUNT_FRAMES)
                page.goto("about:blank")
                time.sleep(3.0)  # start-up work (the first safety check) settles
                before = _cpu_s(proc.pid)
                tabs["closed"].append(_measure_tab(page, seconds))
                idle.append((_cpu_s(proc.pid) - before) / seconds)
                page.goto(f"{base}/studio/")
                page.get_by_text("proposal 1 of").wait_for(timeout=120000)
                time.sleep(2.0)
                before = _cpu_s(proc.pid)
                tabs["playing"].append(_measure_tab(page, seconds))
                watched.append((_cpu_s(proc.pid) - before) / seconds)
                page.get_by_label("Play").uncheck()  # nothing moves from here on
                page.wait_for_timeout(3000)
                tabs["idle"].append(_measure_tab(page, seconds))
                browser.close()
        finally:
            proc.terminate()
            proc.wait(timeout=20)
            shutil.rmtree(data, ignore_errors=True)
            data.parent.joinpath(f"{data.name}.log").unlink(missing_ok=True)
    med_idle, med_watched = statistics.median(idle), statistics.median(watched)
    tab_cost = [i["tab_pct"] - c["tab_pct"] for i, c in
                zip(tabs["idle"], tabs["closed"], strict=True)]
    figures = {case: {key: _summary([m[key] for m in tabs[case]])
                      for key in ("tab_pct", "gpu_pct", "frames_per_s")} for case in tabs}
    return {"seconds": seconds, "runs": runs,
            "idle_core_share": _summary(idle),
            "watched_core_share": _summary(watched),
            "ratio": med_idle / med_watched if med_watched > 0 else None,
            "vs_issue_baseline": med_idle / ISSUE_BASELINE,
            "studio_tab_cpu_pct": _summary(tab_cost),
            "studio_tab_software_gl_pct": figures["idle"]["gpu_pct"],
            "studio_tab_vs_issue_baseline": statistics.median(tab_cost) / TAB_BASELINE_PCT,
            "studio_tab_vs_goal": statistics.median(tab_cost) / TAB_GOAL_PCT,
            "browser": figures}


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
    print(f"\n{'browser':<22} {'tab CPU % (min/med/max)':>24} {'software GL %':>14} "
          f"{'frames/s':>9}")
    browser = out["browser"]
    assert isinstance(browser, dict)
    for case, name in (("closed", "closed tab"), ("playing", "studio, replay playing"),
                       ("idle", "studio, idle")):
        d = browser[case]
        print(f"{name:<22} {d['tab_pct']['min']:>7.1f} {d['tab_pct']['median']:>7.1f} "
              f"{d['tab_pct']['max']:>7.1f}  {d['gpu_pct']['median']:>13.1f} "
              f"{d['frames_per_s']['median']:>9.1f}")
    tab = out["studio_tab_cpu_pct"]
    assert isinstance(tab, dict)
    print(f"idle studio tab over a closed one: {tab['median']:.1f} % of a core (goal ≤ "
          f"{TAB_GOAL_PCT:g} %: ratio {out['studio_tab_vs_goal']:.2f}; issue 32 measured "
          f"{TAB_BASELINE_PCT:g} %: ratio {out['studio_tab_vs_issue_baseline']:.2f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
