"""Tiny job executors for dispatcher tests (importable by Ray workers via PYTHONPATH)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any


def double(job: dict[str, Any]) -> int:
    return 2 * int(job["value"])


def fail(job: dict[str, Any]) -> int:
    raise ValueError(f"bad job {job['value']}")


def die_once(job: dict[str, Any]) -> int:
    """Kill the worker process the first time this job runs; succeed on the retry."""
    marker = Path(job["marker"])
    if not marker.exists():
        marker.write_text("the first attempt killed its worker")
        os._exit(1)
    return 2 * int(job["value"])


def execute_but_kill_once(job: Any, *, victim: str, marker: str) -> Any:
    """Run a real robot job, but kill the worker the first time the ``victim`` job runs."""
    from evogait_worker.execute import execute

    if job.job_id == victim and not Path(marker).exists():
        Path(marker).write_text("killed")
        os._exit(1)
    return execute(job)
