"""The lineage store's contract, run unchanged against SQLite and the real PostgreSQL."""

from __future__ import annotations

import dataclasses
import json
import math
from datetime import UTC, datetime

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sqlalchemy import inspect, text

from evogait.lineage import (
    GenerationStats,
    IntegrityViolationError,
    LearningTrial,
    LineageStore,
    RobotRecord,
    RunStatus,
    UnknownRunError,
)
from evogait.lineage.models import PUBLIC_TABLES
from lineage.lineage_helpers import make_robot, make_run, make_trials

# The public SQL interface as documented (docs/lineage.md); written out here, not imported, so
# that a change to the models that breaks the interface fails this test.
PUBLIC_COLUMNS = {
    "runs": (
        "run_id",
        "name",
        "mode",
        "seed",
        "status",
        "config",
        "created_at",
        "finished_at",
    ),
    "robots": (
        "run_id",
        "robot_id",
        "born_generation",
        "slot",
        "parent1_id",
        "parent2_id",
        "genotype",
        "valid",
        "inherited_speed",
        "learned_speed",
        "learning_delta",
        "fitness",
        "absolute_size",
        "bricks",
        "hinges",
        "width",
        "height",
        "proportion",
        "limbs",
        "coverage",
        "branching",
        "length_of_limbs",
        "symmetry",
    ),
    "population": ("run_id", "generation", "robot_id", "rank"),
    "learning_trials": (
        "run_id",
        "robot_id",
        "trial",
        "generation",
        "speed",
        "predicted_speed",
        "weights",
    ),
    "generations": (
        "run_id",
        "generation",
        "mean_fitness",
        "max_fitness",
        "mean_learning_delta",
        "finished_at",
    ),
}
QUEUE_COLUMNS = (
    "batch",
    "config_hash",
    "evogait_version",
    "lease_owner",
    "lease_heartbeat_at",
    "lease_expires_at",
    "attempts",
)
ROBOT_EXTRA_COLUMNS = ("unstable", "body", "inherited_weights", "learned_weights", "job_seconds")

STATS = GenerationStats(mean_fitness=0.02, max_fitness=0.04, mean_learning_delta=0.01)


def without_timestamp(robot: RobotRecord) -> RobotRecord:
    return dataclasses.replace(robot, recorded_at=None)


def test_public_tables_have_the_documented_columns_first(store: LineageStore) -> None:
    inspector = inspect(store.engine)
    assert set(PUBLIC_TABLES) == set(PUBLIC_COLUMNS)
    for table, expected in PUBLIC_COLUMNS.items():
        columns = [c["name"] for c in inspector.get_columns(table)]
        assert tuple(columns[: len(expected)]) == expected, table
    runs = {c["name"] for c in inspector.get_columns("runs")}
    robots = {c["name"] for c in inspector.get_columns("robots")}
    assert set(QUEUE_COLUMNS) <= runs
    assert set(ROBOT_EXTRA_COLUMNS) <= robots
    survivors = [c["name"] for c in inspector.get_columns("survivors")]
    assert survivors[:4] == ["run_id", "generation", "rank", "robot_id"]
    assert "fitness" in survivors and "symmetry" in survivors


def test_run_round_trip_and_defaults(store: LineageStore) -> None:
    run_id = make_run(store, batch="study-1")
    run = store.get_run(run_id)
    assert (run.name, run.mode, run.seed, run.batch) == (
        "test run",
        "evolution+learning",
        7,
        "study-1",
    )
    assert run.status is RunStatus.QUEUED
    assert json.loads(run.config) == {"mu": 4, "lambda": 2}
    assert run.config_hash == "c0ffee"
    assert run.evogait_version
    assert run.created_at.tzinfo is not None and run.created_at.utcoffset().total_seconds() == 0
    assert abs((datetime.now(UTC) - run.created_at).total_seconds()) < 600
    assert run.started_at is None and run.finished_at is None
    assert run.attempts == 0 and run.lease_owner is None and run.lease_expires_at is None


def test_large_seed_and_bad_input(store: LineageStore) -> None:
    run_id = make_run(store, seed=2**63 - 1)
    assert store.get_run(run_id).seed == 2**63 - 1
    with pytest.raises(ValueError, match="seed"):
        make_run(store, seed=2**63)
    with pytest.raises(ValueError):
        make_run(store, config="{not json")


def test_status_lifecycle(store: LineageStore) -> None:
    run_id = make_run(store)
    store.set_run_status(run_id, RunStatus.RUNNING)
    running = store.get_run(run_id)
    assert running.status is RunStatus.RUNNING and running.started_at is not None
    store.set_run_status(run_id, RunStatus.FAILED, error="worker lost")
    failed = store.get_run(run_id)
    assert failed.finished_at is not None and failed.error == "worker lost"
    store.set_run_status(run_id, RunStatus.RUNNING)  # resumed
    resumed = store.get_run(run_id)
    assert resumed.finished_at is None and resumed.error is None
    assert resumed.started_at == running.started_at
    store.set_run_status(run_id, RunStatus.FINISHED)
    assert store.get_run(run_id).status is RunStatus.FINISHED
    store.update_run_config(run_id, config='{"generations": 40}', config_hash="beef")
    assert store.get_run(run_id).config_hash == "beef"


def test_unknown_run(store: LineageStore) -> None:
    with pytest.raises(UnknownRunError, match="unknown run 999"):
        store.get_run(999)
    with pytest.raises(UnknownRunError):
        store.set_run_status(999, RunStatus.RUNNING)
    with pytest.raises(IntegrityViolationError, match="robot 0 of run 999"):
        store.record_robot(make_robot(999, 0))


def test_list_runs_filters(store: LineageStore) -> None:
    first = make_run(store, batch="a")
    second = make_run(store, batch="b")
    third = make_run(store, batch="a", status=RunStatus.RUNNING)
    assert [r.run_id for r in store.list_runs()] == [first, second, third]
    assert [r.run_id for r in store.list_runs(batch="a")] == [first, third]
    assert [r.run_id for r in store.list_runs(status=RunStatus.RUNNING)] == [third]
    assert store.get_run(third).started_at is not None


def test_robot_and_trials_round_trip(store: LineageStore) -> None:
    run_id = make_run(store)
    robot = make_robot(run_id, 0)
    trials = make_trials(250, len(robot.inherited_weights) or 3)
    assert store.record_robot(robot, trials)
    stored = store.robot(run_id, 0)
    assert stored is not None and stored.recorded_at is not None
    assert without_timestamp(stored) == robot  # weights, speeds, descriptors bit for bit
    assert store.trials(run_id, 0) == trials


def test_learning_delta_and_nulls_in_sql(store: LineageStore) -> None:
    run_id = make_run(store)
    learner = make_robot(run_id, 0, inherited_speed=0.25, learned_speed=0.75, fitness=0.75)
    plain = make_robot(run_id, 1, learned=False)
    store.record_robot(learner)
    store.record_robot(plain)
    with store.engine.connect() as connection:
        rows = connection.execute(
            text(
                "SELECT robot_id, learned_speed, learning_delta, learned_weights, genotype"
                " FROM robots WHERE run_id = :run ORDER BY robot_id"
            ),
            {"run": run_id},
        ).all()
    assert rows[0].learning_delta == pytest.approx(0.5)
    assert rows[1].learned_speed is None and rows[1].learning_delta is None
    assert rows[1].learned_weights is None
    assert json.loads(rows[0].genotype)["rules"]["C"][0] == "C"


def test_duplicate_robot_result_is_a_no_op(store: LineageStore) -> None:
    run_id = make_run(store)
    robot = make_robot(run_id, 0)
    trials = make_trials(25, 3)
    assert store.record_robot(robot, trials) is True
    changed = dataclasses.replace(robot, fitness=99.0)
    assert store.record_robot(changed, make_trials(50, 3, seed=1)) is False
    stored = store.robot(run_id, 0)
    assert stored is not None and stored.fitness == robot.fitness
    assert store.trials(run_id, 0) == trials


def test_non_finite_floats_round_trip(store: LineageStore) -> None:
    run_id = make_run(store)
    robot = make_robot(
        run_id,
        0,
        inherited_speed=math.nan,
        learned_speed=math.inf,
        fitness=-math.inf,
        job_seconds=None,
    )
    trials = [
        LearningTrial(0, 0, math.nan, None, (0.5, -0.5, 0.0)),
        LearningTrial(1, 1, math.inf, -math.inf, (0.1, 0.2, 0.3)),
        LearningTrial(2, 1, -math.inf, math.nan, (0.0, 0.0, 0.0)),
    ]
    store.record_robot(robot, trials)
    stored = store.robot(run_id, 0)
    assert stored is not None
    assert stored.inherited_speed is not None and math.isnan(stored.inherited_speed)
    assert stored.learned_speed == math.inf and stored.fitness == -math.inf
    assert stored.job_seconds is None
    back = store.trials(run_id, 0)
    assert math.isnan(back[0].speed) and back[0].predicted_speed is None
    assert back[1].speed == math.inf and back[1].predicted_speed == -math.inf
    assert back[2].speed == -math.inf
    assert back[2].predicted_speed is not None and math.isnan(back[2].predicted_speed)
    store.commit_generation(
        run_id,
        0,
        population=[0],
        stats=GenerationStats(math.nan, math.inf, None),
        checkpoint="{}",
    )
    (generation,) = store.generations(run_id)
    assert generation.mean_fitness is not None and math.isnan(generation.mean_fitness)
    assert generation.max_fitness == math.inf and generation.mean_learning_delta is None


def test_non_finite_weights_are_refused(store: LineageStore) -> None:
    run_id = make_run(store)
    with pytest.raises(ValueError, match="finite"):
        store.record_robot(make_robot(run_id, 0), [LearningTrial(0, 0, 0.1, None, (math.nan,))])
    assert store.robot(run_id, 0) is None


def test_bulk_trials_paper_size(store: LineageStore) -> None:
    run_id = make_run(store)
    trials = make_trials(250, 150)
    store.record_robot(make_robot(run_id, 0), trials)
    with store.engine.connect() as connection:
        count = connection.execute(
            text("SELECT COUNT(*) FROM learning_trials WHERE run_id = :run"), {"run": run_id}
        ).scalar_one()
    assert count == 250
    assert store.trials(run_id, 0)[-1] == trials[-1]


def test_fetch_robots_of_a_generation_and_by_id(store: LineageStore) -> None:
    run_id = make_run(store)
    for robot_id in range(4):
        store.record_robot(make_robot(run_id, robot_id))
    # Generation 1 arrives out of slot order, as results do.
    store.record_robot(make_robot(run_id, 5, born_generation=1, slot=1, parents=(2, 3)))
    store.record_robot(make_robot(run_id, 4, born_generation=1, slot=0, parents=(0, 1)))
    assert [r.robot_id for r in store.robots_born(run_id, 1)] == [4, 5]
    assert [r.slot for r in store.robots_born(run_id, 1)] == [0, 1]
    assert [r.robot_id for r in store.robots_born(run_id, 0)] == [0, 1, 2, 3]
    assert store.robots_born(run_id, 2) == []
    assert [r.robot_id for r in store.robots(run_id, [5, 1, 42])] == [1, 5]
    assert store.robot(run_id, 42) is None
    other = make_run(store)
    assert store.robots_born(other, 0) == []


def test_parents_must_be_recorded_robots_of_the_same_run(store: LineageStore) -> None:
    run_id = make_run(store)
    other = make_run(store)
    store.record_robot(make_robot(other, 0))
    with pytest.raises(IntegrityViolationError):
        store.record_robot(make_robot(run_id, 1, born_generation=1, slot=0, parents=(0, None)))
    assert store.robot(run_id, 1) is None  # the failed unit of work left nothing behind


def test_commit_generation_is_atomic_and_idempotent(store: LineageStore) -> None:
    run_id = make_run(store)
    for robot_id in range(3):
        store.record_robot(make_robot(run_id, robot_id))
    assert store.latest_checkpoint(run_id) is None
    assert store.commit_generation(
        run_id, 0, population=[2, 0, 1], stats=STATS, checkpoint='{"g": 0}'
    )
    assert store.population(run_id, 0) == [2, 0, 1]
    assert not store.commit_generation(
        run_id, 0, population=[0], stats=STATS, checkpoint='{"other": 1}'
    )
    assert store.population(run_id, 0) == [2, 0, 1]
    checkpoint = store.latest_checkpoint(run_id)
    assert checkpoint is not None and (checkpoint.generation, checkpoint.state) == (0, '{"g": 0}')
    # A survivor that was never recorded: nothing of generation 1 may be left behind.
    with pytest.raises(IntegrityViolationError):
        store.commit_generation(run_id, 1, population=[0, 77], stats=STATS, checkpoint="{}")
    assert [g.generation for g in store.generations(run_id)] == [0]
    assert store.population(run_id, 1) == []
    latest = store.latest_checkpoint(run_id)
    assert latest is not None and latest.generation == 0
    with pytest.raises(ValueError, match="twice"):
        store.commit_generation(run_id, 1, population=[0, 0], stats=STATS, checkpoint="{}")
    store.commit_generation(run_id, 1, population=[1, 2], stats=STATS, checkpoint='{"g": 1}')
    latest = store.latest_checkpoint(run_id)
    assert latest is not None and (latest.generation, latest.state) == (1, '{"g": 1}')
    assert latest.created_at.tzinfo is not None
    (first, _second) = store.generations(run_id)
    assert (first.mean_fitness, first.max_fitness, first.mean_learning_delta) == (0.02, 0.04, 0.01)
    with store.engine.connect() as connection:
        survivors = connection.execute(
            text(
                "SELECT generation, rank, robot_id, fitness FROM survivors"
                " WHERE run_id = :run ORDER BY generation, rank"
            ),
            {"run": run_id},
        ).all()
    assert [(g, r, i) for g, r, i, _ in survivors] == [
        (0, 0, 2),
        (0, 1, 0),
        (0, 2, 1),
        (1, 0, 1),
        (1, 1, 2),
    ]


def test_unit_of_work_rolls_back_as_a_whole(store: LineageStore) -> None:
    run_id = make_run(store)
    with pytest.raises(RuntimeError), store.transaction() as tx:
        tx.record_robot(make_robot(run_id, 0))
        tx.set_run_status(run_id, RunStatus.RUNNING)
        raise RuntimeError("coordinator crashed mid-transaction")
    assert store.robot(run_id, 0) is None
    assert store.get_run(run_id).status is RunStatus.QUEUED
    with store.transaction() as tx:
        tx.record_robot(make_robot(run_id, 0))
        tx.set_run_status(run_id, RunStatus.RUNNING)
    assert store.robot(run_id, 0) is not None


def test_ancestry_walks_both_parents_once(store: LineageStore) -> None:
    r"""Pedigree: 4 = 0×1, 5 = 1×2, 6 = 4×5, 7 = 4×3, 8 = 6×7 (1 and 4 reached twice)."""
    run_id = make_run(store)
    for robot_id in range(4):
        store.record_robot(make_robot(run_id, robot_id))
    children = {4: (0, 1), 5: (1, 2), 6: (4, 5), 7: (4, 3), 8: (6, 7)}
    generation = {4: 1, 5: 1, 6: 2, 7: 2, 8: 3}
    for child, parents in children.items():
        store.record_robot(
            make_robot(
                run_id, child, born_generation=generation[child], slot=child, parents=parents
            )
        )
    lineage = store.ancestry(run_id, 8)
    assert [a.robot_id for a in lineage] == [8, 7, 6, 5, 4, 3, 2, 1, 0]
    by_id = {a.robot_id: a for a in lineage}
    assert (by_id[6].parent1_id, by_id[6].parent2_id) == (4, 5)
    assert by_id[8].born_generation == 3 and by_id[0].parent1_id is None
    assert [a.robot_id for a in store.ancestry(run_id, 5)] == [5, 2, 1]
    assert [a.robot_id for a in store.ancestry(run_id, 0)] == [0]
    assert store.ancestry(run_id, 99) == []
    assert store.runs_with_robot(8) == [run_id]


def test_read_only_store_reads_but_refuses_transactions(
    store: LineageStore, database_url: str
) -> None:
    run_id = make_run(store)
    with LineageStore.open(database_url, read_only=True) as reader:
        assert [r.run_id for r in reader.list_runs()] == [run_id]
        with pytest.raises(PermissionError), reader.transaction():
            pass


def test_sqlite_connection_settings(sqlite_database: str) -> None:
    with LineageStore.open(sqlite_database) as opened, opened.engine.connect() as connection:
        assert connection.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
        assert connection.exec_driver_sql("PRAGMA foreign_keys").scalar() == 1
        assert connection.exec_driver_sql("PRAGMA busy_timeout").scalar() == 60_000


@settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(speeds=st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=1, max_size=8))
def test_any_float_round_trips(store: LineageStore, speeds: list[float]) -> None:
    run_id = make_run(store)
    trials = [LearningTrial(i, 0, s, s, (0.0,)) for i, s in enumerate(speeds)]
    robot = make_robot(run_id, 0, inherited_speed=speeds[0], learned_speed=speeds[-1])
    store.record_robot(robot, trials)
    stored = store.robot(run_id, 0)
    assert stored is not None
    back = [t.speed for t in store.trials(run_id, 0)] + [stored.inherited_speed or 0.0]
    expected = [*speeds, speeds[0] or 0.0]
    for got, want in zip(back, expected, strict=True):
        assert (math.isnan(got) and math.isnan(want)) or got == want


def test_a_reading_unit_of_work_cannot_write(store: LineageStore) -> None:
    run_id = make_run(store)
    with store.reading() as tx:
        assert tx.get_run(run_id).run_id == run_id
        with pytest.raises(PermissionError, match=r"store\.transaction"):
            tx.set_run_status(run_id, RunStatus.RUNNING)
    assert store.get_run(run_id).status is RunStatus.QUEUED
