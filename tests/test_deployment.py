"""docker-compose.yml is valid, and every service runs an entry point that exists in the repo."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
BIN = REPO / "deploy" / "bin"


def compose_config() -> dict[str, object]:
    tool = shutil.which("docker-compose")
    if tool is None:
        message = "docker-compose is not installed (Debian package docker-compose)"
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(message)
        pytest.skip(message)
    done = subprocess.run(
        [tool, "-f", str(REPO / "docker-compose.yml"), "config"],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=False,
        env={**os.environ, "EVOGAIT_DB_PASSWORD": "s3cret"},
    )
    assert done.returncode == 0, done.stderr
    return dict(yaml.safe_load(done.stdout))


def test_compose_file_is_valid_and_has_every_service() -> None:
    services = compose_config()["services"]
    assert isinstance(services, dict)
    assert set(services) == {"postgres", "migrate", "ray-head", "ray-worker", "coordinator"}
    assert "healthcheck" in services["postgres"]
    assert services["migrate"]["depends_on"]["postgres"]["condition"] == "service_healthy"
    assert services["coordinator"]["command"][:2] == ["coordinator", "--follow"]


def test_every_service_command_is_an_executable_script_of_the_repo() -> None:
    services = compose_config()["services"]
    assert isinstance(services, dict)
    for name, service in services.items():
        if "build" not in service:
            continue  # postgres runs the official image
        script = BIN / service["command"][0]
        assert script.is_file() and os.access(script, os.X_OK), f"{name}: {script} is missing"
    dockerfile = (REPO / "Dockerfile").read_text()
    assert "COPY deploy ./deploy" in dockerfile and "deploy/bin:$PATH" in dockerfile


@pytest.mark.parametrize("script", ["coordinator", "migrate", "ray-worker"])
def test_entry_points_refuse_to_start_without_their_settings(script: str) -> None:
    env = {
        k: v for k, v in os.environ.items() if k not in ("EVOGAIT_DATABASE_URL", "RAY_HEAD_ADDRESS")
    }
    done = subprocess.run([str(BIN / script)], capture_output=True, text=True, env=env, check=False)
    assert done.returncode == 2
    assert done.stderr.startswith("error: set ") and len(done.stderr.splitlines()) == 1
