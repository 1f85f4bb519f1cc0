"""The installed ``forkful`` console script, run as a user would."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from server_process import FORKFUL
from server_process import run_cli as _run


def test_console_script_is_installed() -> None:
    assert FORKFUL.is_file(), "pip install -e . puts `forkful` beside the interpreter"


def test_help_and_version_load_no_command(tmp_path: Path) -> None:
    """``--help`` and ``--version`` build the parser from every command group, and import
    none of what the commands themselves use (their imports wait until they run)."""
    out = _run("--version", cwd=tmp_path)
    assert out.returncode == 0 and out.stdout.strip().startswith("forkful "), out
    code = """
import sys
from forkful.cli.main import build_parser, main
for argv in (["--help"], ["serve", "--help"], ["skill", "--help"], ["--version"]):
    try:
        main(argv)
    except SystemExit as exc:
        assert exc.code == 0, (argv, exc.code)
heavy = {"numpy", "scipy", "fastapi", "sqlalchemy", "pydantic", "viser", "pybullet",
         "pinocchio", "cv2", "matplotlib", "uvicorn", "procrastinate", "numba"}
print(sorted(heavy & {name.split(".")[0] for name in sys.modules}))
"""
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, cwd=tmp_path)
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.strip().splitlines()[-1] == "[]", run.stdout[-2000:]


def test_the_parser_is_clear(tmp_path: Path) -> None:
    """Issue 32's command-line points: descriptions, help on every option, the store's
    options only where a command uses the store, and the nearest command suggested."""
    from forkful.cli.main import build_parser

    parser = build_parser()
    commands = next(a for a in parser._actions if a.dest == "command").choices
    uses_store = {"serve", "worker", "studio", "token", "skill", "import", "export"}
    for name, command in commands.items():
        assert command.description, name
        dests = {a.dest for a in command._actions}
        if name in ("skill", "token"):  # groups of actions: the store options are theirs
            continue
        assert ("data_dir" in dests) == (name in uses_store), name
        for action in command._actions:
            assert action.help, (name, action.dest)
    out = _run("serv", cwd=tmp_path)
    assert out.returncode == 2 and "did you mean 'serve'?" in out.stderr, out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_psps_demo_prints_a_table_and_writes_the_plot(tmp_path: Path) -> None:
    out = _run("psps-demo", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert "δ [px]" in lines[1] and "roughness" in lines[1]
    rows = [line.split() for line in lines[2:8]]
    assert [r[1] for r in rows] == ["5", "10", "20", "15", "17.5", "18.75"]
    assert [r[2] for r in rows] == ["success", "success", "failure", "success", "success",
                                    "failure"]
    png = tmp_path / "psps-demo.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000


def test_psps_demo_json(tmp_path: Path) -> None:
    plot = tmp_path / "figs" / "run.png"
    out = _run("psps-demo", "--iterations", "4", "--delta0", "5", "--json", "--plot", str(plot),
               cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert set(data) == {"iterations", "demo_roughness", "best_roughness", "bounds", "plot"}
    assert [i["delta"] for i in data["iterations"]] == [5, 10, 20, 15]
    assert set(data["iterations"][0]) == {"delta", "success", "roughness", "distance"}
    for item in data["iterations"]:
        assert item["distance"] == pytest.approx(item["delta"], rel=1e-6)
    assert data["best_roughness"] < data["demo_roughness"] / 100
    assert data["bounds"] == [15, 20]
    assert Path(data["plot"]) == plot and plot.is_file()


def test_failure_feedback_changes_the_run(tmp_path: Path) -> None:
    plain = json.loads(_run("psps-demo", "--json", "--plot", "a.png", cwd=tmp_path).stdout)
    told = json.loads(_run("psps-demo", "--json", "--plot", "b.png", "--failure-feedback",
                           cwd=tmp_path).stdout)
    assert plain["iterations"][3]["roughness"] != told["iterations"][3]["roughness"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["psps-demo", "--delta0", "0"], "delta0 must be a positive number"),
        (["psps-demo", "--iterations", "0"], "--iterations must be at least 1"),
    ],
)
def test_bad_options_exit_2_with_a_message(tmp_path: Path, args: list[str], message: str) -> None:
    out = _run(*args, cwd=tmp_path)
    assert out.returncode == 2
    assert message in out.stderr and "Traceback" not in out.stderr


def test_transfer_of_the_scoop_onto_its_own_niryo(shared_data: Path, tmp_path: Path) -> None:
    """The issue's command: a real Niryo scoop, replayed on the Niryo, is feasible."""
    scoop = shared_data / "demonstrations" / "niryo_one" / "scoop_yogurt.txt"
    common = ["transfer", "--robot", "niryo_one", "--source-robot", "niryo_one",
              "--trajectory", str(scoop), "--json"]
    for where in (["--food", "0.31", "0.10"], ["--food", "0.31", "0.10", "--slowdown", "5"],
                  ["--as-recorded"]):
        out = _run(*common, *where, cwd=tmp_path)
        assert out.returncode == 0, out.stderr
        summary = json.loads(out.stdout)
        assert summary["feasible"] is True, (where, summary["reasons"])
        assert "self_collision" not in summary["reasons"] and "velocity" not in summary["reasons"]


def test_serve_refuses_a_worker_count_out_of_bounds(tmp_path) -> None:
    for count in ("0", "-3", "65"):
        out = _run("serve", "--data-dir", str(tmp_path), "--workers", count, cwd=tmp_path)
        assert out.returncode != 0 and "--workers must be 1 to 64" in out.stderr, out.stderr

