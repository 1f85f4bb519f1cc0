"""What can be checked of the deployment files without a Docker engine."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[2]
DOCKER = REPO / "docker"


def _compose() -> list[str]:
    if shutil.which("docker"):
        probe = subprocess.run(["docker", "compose", "version"], capture_output=True)
        if probe.returncode == 0:
            return ["docker", "compose"]
    if shutil.which("docker-compose"):
        return ["docker-compose"]
    pytest.skip("no compose client (docker compose or docker-compose) on this machine")


def test_compose_file_parses(tmp_path: Path) -> None:
    out = subprocess.run([*_compose(), "-f", str(DOCKER / "compose.yaml"), "config"],
                         capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    config = yaml.safe_load(out.stdout)
    app, db = config["services"]["forkful"], config["services"]["db"]
    assert app["command"][:2] == ["forkful", "serve"]
    assert {"pgdata", "forkful-data"} <= set(config["volumes"])
    assert any(str(v).startswith("forkful-data:/data") for v in app["volumes"])
    assert {s["source"] for s in app["secrets"]} == {"admin_token", "db_password"}
    assert app["environment"]["FORKFUL_ADMIN_TOKEN_FILE"] == "/run/secrets/admin_token"
    assert app["environment"]["FORKFUL_DATABASE_URL"].startswith("postgresql://")
    assert app["depends_on"]["db"]["condition"] == "service_healthy"
    assert db["image"].startswith("postgres")


def test_dockerfile_is_multistage_non_root_and_runs_forkful_serve() -> None:
    text = (DOCKER / "Dockerfile").read_text()
    assert len(re.findall(r"^FROM ", text, re.M)) >= 2
    final = text.rsplit("\nFROM ", 1)[1]
    user = re.search(r"^USER (\S+)", final, re.M)
    assert user and user.group(1) not in ("root", "0")
    assert "/api/health" in re.search(r"HEALTHCHECK.*?(?=\n\S)", final, re.S).group(0)
    cmd = re.search(r'^CMD \[(.*)\]', final, re.M).group(1)
    assert [c.strip().strip('"') for c in cmd.split(",")][:2] == ["forkful", "serve"]
    readme = (REPO / "README.md").read_text()
    assert "forkful serve" in readme.split("## Set-up on a fresh machine", 1)[1].split("##")[0]

# The wheel the image installs is checked in tests/forkful/test_package.py.
