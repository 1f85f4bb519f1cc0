"""What can be checked of the deployment files without a Docker engine."""

from __future__ import annotations

import json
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


def _config(tmp_path: Path) -> dict:
    out = subprocess.run([*_compose(), "-f", str(DOCKER / "compose.yaml"), "config"],
                         capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    return yaml.safe_load(out.stdout)


def test_compose_file_parses(tmp_path: Path) -> None:
    config = _config(tmp_path)
    services = config["services"]
    assert set(services) == {"db", "api", "worker", "studio", "proxy"}
    db = services["db"]
    assert db["image"].startswith("postgres")
    for name in ("api", "worker", "studio"):
        app = services[name]
        assert app["depends_on"]["db"]["condition"] == "service_healthy"
        assert any(str(v).startswith("forkful-data:/data") or
                   (isinstance(v, dict) and v.get("source") == "forkful-data")
                   for v in app["volumes"])
        assert {s["source"] for s in app["secrets"]} == {"admin_token", "db_password"}
        env = app["environment"]
        assert env["FORKFUL_ADMIN_TOKEN_FILE"] == "/run/secrets/admin_token"
        assert env["FORKFUL_DATABASE_URL"].startswith("postgresql://")
        assert env["FORKFUL_JOBS"] == "queue"
    assert {"pgdata", "forkful-data"} <= set(config["volumes"])
    for name, service in services.items():  # every part says whether it is healthy
        assert service["healthcheck"]["test"], name


def test_compose_runs_two_replicas_two_workers_and_the_studio(tmp_path: Path) -> None:
    """What each service runs parses with Forkful's own command line, and the parts
    point at each other: the replicas relay /studio/ to the studio's port and believe
    X-Forwarded-For from the proxy alone."""
    from forkful.cli.main import build_parser

    services = _config(tmp_path)["services"]
    api, worker, studio, proxy = (services[n] for n in ("api", "worker", "studio", "proxy"))
    assert api["deploy"]["replicas"] == 2 and worker["deploy"]["replicas"] == 2
    parser = build_parser()
    serve = parser.parse_args(api["command"][1:])
    assert serve.command == "serve" and serve.viser_port == 0 and serve.host == "0.0.0.0"
    assert parser.parse_args(worker["command"][1:]).command == "worker"
    studio_args = parser.parse_args(studio["command"][1:])
    assert studio_args.command == "studio" and studio_args.viser_host == "0.0.0.0"
    assert api["environment"]["FORKFUL_STUDIO_UPSTREAM"] == (
        f"ws://studio:{studio_args.viser_port}")
    assert "ports" not in api and "ports" not in studio  # only the proxy is published
    address = proxy["networks"]["forkful"]["ipv4_address"]
    assert json.loads(api["environment"]["FORKFUL_TRUSTED_PROXIES"]) == [address]
    assert proxy["depends_on"]["api"]["condition"] == "service_healthy"
    nginx = (DOCKER / "nginx.conf").read_text()
    assert f"server api:{serve.port}" in nginx and "proxy_buffering off" in nginx
    assert "Upgrade $http_upgrade" in nginx  # the studio's WebSocket
    worker_check = " ".join(worker["healthcheck"]["test"])
    heartbeat = parser.parse_args(worker["command"][1:]).heartbeat_file
    assert heartbeat and heartbeat in worker_check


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
