"""SIGKILL the coordinator at random instants, resume each time: the lineage is unchanged."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from support.cli import invoke
from support.tiny import TINY_STUDY, lineage, rows, write_tiny_study

STUDY = TINY_STUDY.replace("modes: [evolution, evolution+learning]", "modes: [evolution+learning]")


def start(log: Path, *args: str) -> subprocess.Popen[bytes]:
    """Start a coordinator; its stderr is appended to ``log``."""
    with log.open("ab") as sink:  # the child keeps its own copy of the descriptor
        return subprocess.Popen(
            [sys.executable, "-m", "evogait", *args, "--dispatcher", "local", "--quiet"],
            stdout=subprocess.DEVNULL,
            stderr=sink,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )


def recorded(db: Path) -> int:
    try:
        return int(rows(db, "SELECT count(*) FROM robots")[0][0]) if db.exists() else 0
    except Exception:  # the schema is being created at this very moment
        return 0


def finished(db: Path) -> bool:
    return rows(db, "SELECT status FROM runs") == [("finished",)]


def wait_for_progress(db: Path, process: subprocess.Popen[bytes], beyond: int) -> None:
    """Block until the process has recorded more than ``beyond`` robots (or has exited)."""
    deadline = time.monotonic() + 120
    while process.poll() is None and recorded(db) <= beyond:
        assert time.monotonic() < deadline, "the coordinator made no progress"
        time.sleep(0.02)


def test_killed_and_resumed_run_equals_the_uninterrupted_one(tmp_path: Path) -> None:
    study = write_tiny_study(tmp_path, STUDY)
    reference_db = tmp_path / "reference.db"
    done = invoke(
        "run", str(study), "--db", f"sqlite:///{reference_db}", "--quiet", "--dispatcher", "local"
    )
    assert done.exit_code == 0, done.stderr

    db = tmp_path / "crashed.db"
    url = f"sqlite:///{db}"
    log = tmp_path / "coordinators.log"
    rng = np.random.default_rng(2026)
    process = start(log, "run", str(study), "--db", url)
    kills_at: list[int] = []
    while len(kills_at) < 5:
        # Kill at a random instant while the coordinator is working: after it has recorded
        # something new, within the next ~0.4 s (mid-job, mid-write or mid-commit).
        wait_for_progress(db, process, beyond=kills_at[-1] if kills_at else 0)
        try:
            process.wait(timeout=rng.uniform(0.0, 0.4))
            break  # it finished before the kill
        except subprocess.TimeoutExpired:
            process.send_signal(signal.SIGKILL)
            process.wait()
            kills_at.append(recorded(db))
        if finished(db):
            break  # the kill came after the last commit, while the process was printing
        process = start(log, "resume", "1", "--db", url)
    if not finished(db):
        assert process.wait(timeout=300) == 0, log.read_text()[-2000:]
    assert len(kills_at) >= 3, f"the run should have been killed several times: {kills_at}"
    assert rows(db, "SELECT status FROM runs") == [("finished",)]
    assert lineage(db, 1) == lineage(reference_db, 1)
