"""submit / work / cancel / status on a SQLite file, in-process."""

from __future__ import annotations

import fcntl
import json
from pathlib import Path

from support.cli import invoke
from support.tiny import TINY_STUDY, rows, write_tiny_study

ONE_MODE = TINY_STUDY.replace("[evolution, evolution+learning]", "[evolution]")


def test_submit_then_work_finishes_every_run(tmp_path: Path) -> None:
    study = write_tiny_study(tmp_path, ONE_MODE)
    db = f"sqlite:///{tmp_path / 'q.db'}"
    submitted = invoke("submit", str(study), "--repetitions", "3", "--name", "batch-a", "--db", db)
    assert submitted.exit_code == 0, submitted.stderr
    assert submitted.stdout.split() == ["1", "2", "3"]
    status = json.loads(invoke("status", "--json", "--db", db).stdout)
    assert [(r["batch"], r["status"]) for r in status] == [("batch-a", "queued")] * 3
    assert len({r["name"] for r in status}) == 3

    worked = invoke("work", "--max-runs", "2", "--dispatcher", "local", "-q", "--db", db)
    assert worked.exit_code == 0, worked.stderr
    assert "worked 3 runs" in worked.stderr
    assert rows(tmp_path / "q.db", "SELECT DISTINCT status FROM runs") == [("finished",)]
    seeds = rows(tmp_path / "q.db", "SELECT DISTINCT seed FROM runs")
    assert len(seeds) == 3  # each repetition its own seed


def test_cancel_by_batch_leaves_other_batches(tmp_path: Path) -> None:
    study = write_tiny_study(tmp_path, ONE_MODE)
    db = f"sqlite:///{tmp_path / 'c.db'}"
    invoke("submit", str(study), "--name", "keep", "--db", db)
    invoke("submit", str(study), "--name", "drop", "--repetitions", "2", "--db", db)
    cancelled = invoke("cancel", "--batch", "drop", "--db", db)
    assert cancelled.exit_code == 0 and "cancelled 2 runs: 2 3" in cancelled.stderr
    assert invoke("work", "--dispatcher", "local", "-q", "--db", db).exit_code == 0
    assert rows(tmp_path / "c.db", "SELECT run_id, status FROM runs ORDER BY run_id") == [
        (1, "finished"),
        (2, "cancelled"),
        (3, "cancelled"),
    ]
    assert invoke("cancel", "--db", db).exit_code == 2
    missing = invoke("cancel", "99", "--db", db)
    assert missing.exit_code == 2 and missing.stderr.strip() == "error: unknown run 99"


def test_one_coordinator_per_sqlite_file(tmp_path: Path) -> None:
    path = tmp_path / "l.db"
    invoke("db", "upgrade", "--db", f"sqlite:///{path}")
    with open(f"{path}.coordinator.lock", "a+") as held:  # as a live coordinator holds it
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        second = invoke("work", "--dispatcher", "local", "--db", f"sqlite:///{path}")
    assert second.exit_code == 2
    assert second.stderr.strip().splitlines() == [
        f"error: {path}: another coordinator is working this SQLite file; SQLite admits one "
        "at a time (use PostgreSQL to run several)"
    ]


def test_submit_names_a_bad_config(tmp_path: Path) -> None:
    path = write_tiny_study(tmp_path, "repetitions: 0\n")
    result = invoke("submit", str(path), "--db", f"sqlite:///{tmp_path / 'x.db'}")
    assert result.exit_code == 2
    assert result.stderr.startswith(f"error: {path}: repetitions:")
