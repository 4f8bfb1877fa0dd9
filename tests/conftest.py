"""Shared fixtures: a local Ray runtime for the tests marked ``ray``."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest

TESTS_DIR = Path(__file__).resolve().parent
REPO_DIR = TESTS_DIR.parent


@pytest.fixture(scope="session")
def ray_runtime() -> Iterator[None]:
    """One local Ray runtime (2 CPUs) shared by the Ray tests; workers can import tests/support."""
    import ray

    paths = [str(TESTS_DIR), str(REPO_DIR / "platform"), str(REPO_DIR / "workers")]
    ray.init(
        address="local",  # never join a `ray start` cluster of another test
        num_cpus=2,
        include_dashboard=False,
        logging_level="error",
        log_to_driver=False,
        runtime_env={"env_vars": {"PYTHONPATH": os.pathsep.join(paths)}},
    )
    try:
        yield
    finally:
        ray.shutdown()
