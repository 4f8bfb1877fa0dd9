"""``evogait run`` end to end at a tiny scale: the paper's bookkeeping, checked in SQL."""

from __future__ import annotations

from pathlib import Path

import pytest

from support.cli import invoke
from support.tiny import rows, write_tiny_study

MU, LAM, GENERATIONS, BUDGET = 6, 3, 3, 4 + 4


@pytest.fixture(scope="module")
def finished_db(tmp_path_factory: pytest.TempPathFactory) -> Path:
    directory = tmp_path_factory.mktemp("e2e")
    db = directory / "lineage.db"
    result = invoke(
        "run",
        str(write_tiny_study(directory)),
        "--db",
        f"sqlite:///{db}",
        "--dispatcher",
        "local",
        "--quiet",
    )
    assert result.exit_code == 0, result.stderr
    return db


def test_both_runs_finish(finished_db: Path) -> None:
    assert rows(finished_db, "SELECT run_id, mode, status FROM runs ORDER BY run_id") == [
        (1, "evolution", "finished"),
        (2, "evolution+learning", "finished"),
    ]


def test_robot_count_is_mu_plus_lambda_per_generation(finished_db: Path) -> None:
    counts = rows(finished_db, "SELECT run_id, count(*) FROM robots GROUP BY run_id")
    assert counts == [(1, MU + LAM * GENERATIONS), (2, MU + LAM * GENERATIONS)]
    born = rows(
        finished_db,
        "SELECT born_generation, count(*) FROM robots WHERE run_id = 1 GROUP BY born_generation",
    )
    assert born == [(0, MU)] + [(g, LAM) for g in range(1, GENERATIONS + 1)]


def test_every_child_has_two_recorded_parents(finished_db: Path) -> None:
    orphans = rows(
        finished_db,
        "SELECT c.run_id, c.robot_id FROM robots c"
        " LEFT JOIN robots p1 ON p1.run_id = c.run_id AND p1.robot_id = c.parent1_id"
        " LEFT JOIN robots p2 ON p2.run_id = c.run_id AND p2.robot_id = c.parent2_id"
        " WHERE c.born_generation > 0 AND (p1.robot_id IS NULL OR p2.robot_id IS NULL"
        "   OR c.parent1_id = c.parent2_id OR p1.born_generation >= c.born_generation)",
    )
    assert orphans == []
    assert rows(
        finished_db,
        "SELECT count(*) FROM robots WHERE born_generation = 0 AND parent1_id IS NOT NULL",
    ) == [(0,)]


def test_population_sizes_per_generation(finished_db: Path) -> None:
    sizes = rows(
        finished_db,
        "SELECT run_id, generation, count(DISTINCT robot_id) FROM population"
        " GROUP BY run_id, generation ORDER BY run_id, generation",
    )
    assert sizes == [(r, g, MU) for r in (1, 2) for g in range(GENERATIONS + 1)]
    assert rows(finished_db, "SELECT count(*) FROM generations") == [(2 * (GENERATIONS + 1),)]


def test_every_learning_robot_has_exactly_its_budget_of_trials(finished_db: Path) -> None:
    per_robot = rows(
        finished_db,
        "SELECT r.hinges > 0 AND r.valid, count(t.trial) FROM robots r"
        " LEFT JOIN learning_trials t ON t.run_id = r.run_id AND t.robot_id = r.robot_id"
        " WHERE r.run_id = 2 GROUP BY r.robot_id",
    )
    assert {count for learns, count in per_robot if learns} == {BUDGET}
    assert {count for learns, count in per_robot if not learns} <= {0}
    assert rows(finished_db, "SELECT count(*) FROM learning_trials WHERE run_id = 1") == [(0,)]


def test_learning_delta_is_learned_minus_inherited(finished_db: Path) -> None:
    deltas = rows(
        finished_db,
        "SELECT learning_delta, learned_speed - inherited_speed, fitness, learned_speed"
        " FROM robots WHERE run_id = 2 AND valid",
    )
    assert deltas
    for delta, difference, fitness, learned in deltas:
        assert delta == pytest.approx(difference, abs=1e-12)
        assert fitness == learned
        assert delta >= -1e-12  # row 0 of the learner is the inherited brain
    assert rows(
        finished_db,
        "SELECT count(*) FROM robots WHERE run_id = 1 AND (learned_speed IS NOT NULL"
        " OR learning_delta IS NOT NULL OR fitness IS NOT inherited_speed)",
    ) == [(0,)]


def test_status_lists_the_runs(finished_db: Path) -> None:
    result = invoke("status", "--db", f"sqlite:///{finished_db}", "--json")
    assert result.exit_code == 0, result.stderr
    assert '"status": "finished"' in result.stdout


def test_a_bad_config_names_the_file_and_field(tmp_path: Path) -> None:
    path = write_tiny_study(tmp_path, "evolution:\n  offspring_size: 0\n")
    result = invoke("run", str(path), "--db", f"sqlite:///{tmp_path / 'x.db'}")
    assert result.exit_code == 2
    assert result.stderr.strip().splitlines() == [
        f"error: {path}: evolution.offspring_size: Input should be greater than or equal to 1"
    ]
