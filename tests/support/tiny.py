"""A tiny study that runs both modes end to end in seconds."""

from __future__ import annotations

import sqlite3
from pathlib import Path
from typing import Any

TINY_STUDY = """\
name: tiny
modes: [evolution, evolution+learning]
seed: 7
evolution:
  population_size: 6
  offspring_size: 3
  generations: 3
learner:
  population_size: 4
  generations: 2
simulation:
  time_s: 1.0
"""


def write_tiny_study(directory: Path, text: str = TINY_STUDY) -> Path:
    path = directory / "tiny.yaml"
    path.write_text(text)
    return path


def rows(db: Path, sql: str, *params: Any) -> list[tuple[Any, ...]]:
    with sqlite3.connect(db) as connection:
        return [tuple(r) for r in connection.execute(sql, params)]


LINEAGE_QUERIES = {
    "robots": "SELECT robot_id, born_generation, slot, parent1_id, parent2_id, genotype, valid,"
    " inherited_speed, learned_speed, fitness FROM robots WHERE run_id = :run_id"
    " ORDER BY robot_id",
    "population": "SELECT generation, robot_id, rank FROM population WHERE run_id = :run_id"
    " ORDER BY generation, rank",
    "trials": "SELECT robot_id, trial, generation, speed, predicted_speed, weights"
    " FROM learning_trials WHERE run_id = :run_id ORDER BY robot_id, trial",
}


def lineage(db: Path | str, run_id: int) -> dict[str, list[tuple[Any, ...]]]:
    """Everything that must match between two runs of the same seed, row for row.

    ``db`` is a SQLite file or any database URL.
    """
    from sqlalchemy import create_engine, text

    url = db if isinstance(db, str) else f"sqlite:///{db}"
    engine = create_engine(url)
    try:
        with engine.connect() as connection:
            return {
                name: [tuple(r) for r in connection.execute(text(sql), {"run_id": run_id})]
                for name, sql in LINEAGE_QUERIES.items()
            }
    finally:
        engine.dispose()
