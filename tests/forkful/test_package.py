"""One import package: a built wheel installs ``forkful`` and nothing else beside it."""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

import forkful

REPO = Path(__file__).resolve().parents[2]


def test_the_public_face_loads_every_name_it_lists() -> None:
    assert set(forkful.__all__) == {"__version__", *forkful._EXPORTS}
    for name in forkful._EXPORTS:
        value = getattr(forkful, name)
        assert value.__module__.startswith("forkful."), name
    from importlib.metadata import version

    assert forkful.__version__ == version("forkful")
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        _ = forkful.nope


def test_no_module_imports_the_old_top_level_names() -> None:
    """``server``, ``web`` and ``robots`` exist only as ``forkful.*``, in code and tests."""
    bad = []
    for folder in ("forkful", "tests", "bench"):
        for path in (REPO / folder).rglob("*.py"):
            for n, line in enumerate(path.read_text().splitlines(), 1):
                words = line.split()
                if len(words) >= 2 and words[0] in ("from", "import") and \
                        words[1].split(".")[0] in ("server", "web", "robots"):
                    bad.append(f"{path.relative_to(REPO)}:{n}: {line.strip()}")
    assert not bad, "\n".join(bad)


def test_the_folder_is_the_package(tmp_path: Path) -> None:
    """A bare copy of ``forkful/`` on ``sys.path`` imports, not installed, and every module
    ``pkgutil`` walks is a file of that folder at the path its name says."""
    import shutil

    shutil.copytree(REPO / "forkful", tmp_path / "forkful",
                    ignore=shutil.ignore_patterns("__pycache__"))
    code = """
import pkgutil, sys
import forkful
names = [m.name for m in pkgutil.walk_packages(forkful.__path__, "forkful.")]
import forkful.server.app, forkful.teaching.psps, forkful.cli.main
print(forkful.__file__, forkful.__version__)
print(len(names))
"""
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, cwd=tmp_path, env=env)
    assert out.returncode == 0, out.stderr[-2000:]
    where, count = out.stdout.split("\n")[:2]
    assert where.startswith(str(tmp_path / "forkful" / "__init__.py")), where
    files = list((REPO / "forkful").rglob("*.py"))
    assert int(count) == len([f for f in files if f.name != "__init__.py"]) + len(
        [f for f in files if f.name == "__init__.py" and f.parent != REPO / "forkful"])
    assert (REPO / "forkful" / "py.typed").is_file()


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out_dir = tmp_path_factory.mktemp("wheel")
    # No build isolation: the build uses this venv's setuptools, so it needs no network.
    out = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-index",
                          "--no-build-isolation", "-w", str(out_dir), str(REPO)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    (whl,) = out_dir.glob("forkful-*.whl")
    return whl


def test_the_wheel_holds_only_forkful(wheel: Path) -> None:
    tops = {name.split("/", 1)[0] for name in zipfile.ZipFile(wheel).namelist()}
    assert tops == {"forkful", f"forkful-{forkful.__version__}.dist-info"}, tops


def test_a_fresh_venv_gets_one_package_that_serves(wheel: Path, tmp_path: Path) -> None:
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True,
                   timeout=120)
    py = venv / "bin" / "python"
    site = Path(subprocess.run([py, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                               capture_output=True, text=True, check=True).stdout.strip())
    # Install the wheel alone, offline. Its dependencies come from this venv's site-packages
    # through a plain path line, which adds the directory without running its .pth files;
    # those are copied (pinocchio's cmeel needs its own), all but the editable install of
    # the checkout, which must not be active in the fresh venv.
    out = subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install",
                          "--no-deps", "--no-index", str(wheel)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    ours = Path(sysconfig.get_path("purelib"))
    (site / "00_test_dependencies.pth").write_text(f"{ours}\n")
    for pth in ours.glob("*.pth"):
        if "forkful" not in pth.name:
            (site / pth.name).write_text(pth.read_text())

    entries = {p.name for p in site.iterdir()}
    assert not entries & {"server", "web", "robots"}, entries
    assert "forkful" in entries
    package = site / "forkful"
    for urdf in ("niryo_one", "niryo_one_v2", "kinova_mico", "pepper_left_arm"):
        assert (package / "robots" / "models" / "urdf" / f"{urdf}.urdf").is_file(), urdf
    for robot in ("niryo_one", "niryo_one_v2", "kinova_mico", "pepper_left_arm", "ur5"):
        # the allowed-collision matrices the collision checks read
        assert (package / "robots" / "models" / "urdf" / f"{robot}.srdf").is_file(), robot
    for page in ("index.html", "app.js", "skills.js", "style.css"):
        assert (package / "web" / "static" / page).is_file(), page
    for addition in ("a11y.js", "a11y.css", "known-refusals.js"):
        assert (package / "web" / "studio" / addition).is_file(), addition

    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    run = subprocess.run([venv / "bin" / "forkful", "serve", "--help"], capture_output=True,
                         text=True, timeout=120, cwd=tmp_path, env=env)
    assert run.returncode == 0, run.stderr[-3000:]
    assert "--viser-port" in run.stdout
    where = subprocess.run(
        [py, "-c", "import forkful, forkful.server.app as a, forkful.robots as r;"
                   "print(forkful.__file__, a.__file__, r.__file__, forkful.__version__);"
                   "print(a.STATIC_DIR.is_dir())"],
        capture_output=True, text=True, timeout=120, cwd=tmp_path, env=env)
    assert where.returncode == 0, where.stderr[-3000:]
    paths, static = where.stdout.split("\n")[:2]
    assert all(p.startswith(str(site)) for p in paths.split()[:3]), paths
    assert paths.split()[3] == forkful.__version__
    assert static == "True"


def test_what_teaches_and_serves_loads_no_pybullet() -> None:
    """The API, the command line and the queue import no simulation: PyBullet loads only
    in the process that checks, replays or runs a simulated arm (the worker, the studio,
    a live run). The robot kinds still list ``sim``, and making one loads it."""
    code = """
import sys
import forkful.server.app, forkful.cli.main, forkful.server.jobs.postgres_queue
from forkful.robots.robot import make_config, make_robot, robot_types
assert "sim" in robot_types(), robot_types()
assert "pybullet" not in sys.modules, "imported without a simulation"
robot = make_robot(make_config("sim", "ur5"))
assert "pybullet" in sys.modules and type(robot).__name__ == "SimRobot"
print("ok")
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, cwd=REPO)
    assert out.returncode == 0 and out.stdout.strip().endswith("ok"), out.stderr[-2000:]
