"""Resuming: safe config changes extend a run, unsafe ones are refused; Ctrl-C stops cleanly."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from support.cli import invoke
from support.tiny import TINY_STUDY, rows, write_tiny_study

ONE_MODE = TINY_STUDY.replace("[evolution, evolution+learning]", "[evolution]")


def test_more_generations_extend_a_finished_run_and_other_changes_are_refused(
    tmp_path: Path,
) -> None:
    study = write_tiny_study(tmp_path, ONE_MODE)
    db = f"sqlite:///{tmp_path / 'l.db'}"
    assert invoke("run", str(study), "--db", db, "--dispatcher", "local", "-q").exit_code == 0

    again = invoke("resume", "1", "--db", db, "--dispatcher", "local", "-q")
    assert again.exit_code == 2 and "has finished" in again.stderr

    other_seed = tmp_path / "seed.yaml"
    other_seed.write_text(ONE_MODE.replace("population_size: 6", "population_size: 7"))
    refused = invoke(
        "resume", "1", "--config", str(other_seed), "--db", db, "--dispatcher", "local"
    )
    assert refused.exit_code == 2
    assert refused.stderr.strip().splitlines() == [
        f"error: {other_seed}: changes evolution.population_size of run 1; a resumed run may "
        "only change generations and worker settings"
    ]

    longer = tmp_path / "longer.yaml"
    longer.write_text(
        ONE_MODE.replace("generations: 3", "generations: 5", 1).replace(
            "seed: 7", "seed: 7\nworkers:\n  max_retries: 1"
        )
    )
    extended = invoke(
        "resume", "1", "--config", str(longer), "--db", db, "--dispatcher", "local", "-q"
    )
    assert extended.exit_code == 0, extended.stderr
    path = tmp_path / "l.db"
    assert rows(path, "SELECT status FROM runs") == [("finished",)]
    assert rows(path, "SELECT max(generation) FROM population") == [(5,)]
    assert rows(path, "SELECT count(*) FROM robots") == [(6 + 3 * 5,)]


def test_resume_of_an_unknown_run_is_one_line(tmp_path: Path) -> None:
    result = invoke("resume", "42", "--db", f"sqlite:///{tmp_path / 'e.db'}")
    assert result.exit_code == 2
    assert result.stderr.strip() == "error: unknown run 42"


def test_ctrl_c_commits_and_says_how_to_resume(tmp_path: Path) -> None:
    study = write_tiny_study(tmp_path, TINY_STUDY.replace("generations: 3", "generations: 8", 1))
    db = tmp_path / "c.db"
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "evogait",
            "run",
            str(study),
            "--db",
            f"sqlite:///{db}",
            "--dispatcher",
            "local",
            "-q",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    deadline = time.monotonic() + 120
    while not (db.exists() and _generations(db) >= 1):
        assert time.monotonic() < deadline and process.poll() is None
        time.sleep(0.05)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130
    assert "resume with: evogait resume 1 2" in stderr
    assert "Traceback" not in stderr
    assert rows(db, "SELECT DISTINCT status FROM runs") == [("queued",)]
    resumed = invoke("resume", "1", "2", "--db", f"sqlite:///{db}", "--dispatcher", "local", "-q")
    assert resumed.exit_code == 0, resumed.stderr
    assert rows(db, "SELECT DISTINCT status FROM runs") == [("finished",)]
    assert rows(db, "SELECT count(*) FROM robots") == [(2 * (6 + 3 * 8),)]


def _generations(db: Path) -> int:
    try:
        return int(rows(db, "SELECT count(*) FROM generations")[0][0])
    except Exception:
        return 0
