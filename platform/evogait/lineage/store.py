"""The lineage store: the coordinator's only way to write, with explicit units of work.

Every write is idempotent — unique keys plus insert-or-ignore — so a job result delivered twice
(a retried Ray task) or a generation committed again after a crash is a no-op. A generation's
population, statistics and checkpoint go in one transaction, so a resumed run sees all or none.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from datetime import UTC, datetime
from types import TracebackType
from typing import Any, Final, Self

from sqlalchemy import Connection, Engine, Table, exc, func, insert, select, update
from sqlalchemy.dialects import postgresql, sqlite
from sqlalchemy.engine import URL, Row
from sqlalchemy.sql.dml import Insert

import evogait
from evogait.core.descriptors import DESCRIPTOR_NAMES, Descriptors
from evogait.lineage import queries
from evogait.lineage.engine import (
    connection_errors,
    describe_error,
    is_postgresql,
    make_engine,
    masked,
    parse_url,
    resolve_url,
    writer,
)
from evogait.lineage.errors import IntegrityViolationError, UnknownRunError
from evogait.lineage.migrate import ensure_schema
from evogait.lineage.models import (
    CheckpointRow,
    GenerationRow,
    PopulationRow,
    RobotRow,
    RunRow,
    RunStatus,
    TrialRow,
    table_of,
)
from evogait.lineage.records import (
    Ancestor,
    Checkpoint,
    GenerationRecord,
    GenerationStats,
    LearningTrial,
    RobotRecord,
    RunRecord,
)

_RUNS: Final = table_of(RunRow)
_ROBOTS: Final = table_of(RobotRow)
_TRIALS: Final = table_of(TrialRow)
_GENERATIONS: Final = table_of(GenerationRow)
_POPULATION: Final = table_of(PopulationRow)
_CHECKPOINTS: Final = table_of(CheckpointRow)

#: Seeds are stored as signed 64-bit integers.
MAX_SEED: Final = 2**63 - 1


def utc_now() -> datetime:
    return datetime.now(UTC)


def encode_weights(weights: Iterable[float]) -> str:
    """Weights as compact JSON text; ``repr`` floats, so they read back bit for bit."""
    values = [float(w) for w in weights]
    if not all(math.isfinite(v) for v in values):
        # Weights are clipped to [-1, 1]; a NaN here is an upstream bug, not a result to keep.
        raise ValueError("controller weights must be finite")
    return json.dumps(values, separators=(",", ":"))


def decode_weights(text: str) -> tuple[float, ...]:
    return tuple(float(w) for w in json.loads(text))


def _insert_ignore(connection: Connection, table: Table) -> Insert:
    """``INSERT … ON CONFLICT DO NOTHING`` in the connection's dialect."""
    if is_postgresql(connection):
        return postgresql.insert(table).on_conflict_do_nothing()
    return sqlite.insert(table).on_conflict_do_nothing()


def _run_record(row: Row[Any]) -> RunRecord:
    return RunRecord(
        run_id=row.run_id,
        name=row.name,
        mode=row.mode,
        seed=row.seed,
        status=RunStatus(row.status),
        config=row.config,
        config_hash=row.config_hash,
        batch=row.batch,
        evogait_version=row.evogait_version,
        created_at=row.created_at,
        started_at=row.started_at,
        finished_at=row.finished_at,
        lease_owner=row.lease_owner,
        lease_heartbeat_at=row.lease_heartbeat_at,
        lease_expires_at=row.lease_expires_at,
        attempts=row.attempts,
        error=row.error,
    )


def _robot_record(row: Row[Any]) -> RobotRecord:
    mapping = row._mapping
    return RobotRecord(
        run_id=row.run_id,
        robot_id=row.robot_id,
        born_generation=row.born_generation,
        slot=row.slot,
        parent1_id=row.parent1_id,
        parent2_id=row.parent2_id,
        genotype=row.genotype,
        body=row.body,
        valid=bool(row.valid),
        unstable=bool(row.unstable),
        inherited_weights=decode_weights(row.inherited_weights),
        learned_weights=None
        if row.learned_weights is None
        else decode_weights(row.learned_weights),
        inherited_speed=row.inherited_speed,
        learned_speed=row.learned_speed,
        fitness=row.fitness,
        descriptors=Descriptors(**{name: mapping[name] for name in DESCRIPTOR_NAMES}),
        job_seconds=row.job_seconds,
        worker=row.worker,
        recorded_at=row.recorded_at,
    )


def _robot_values(robot: RobotRecord, recorded_at: datetime) -> dict[str, Any]:
    values: dict[str, Any] = {
        "run_id": robot.run_id,
        "robot_id": robot.robot_id,
        "born_generation": robot.born_generation,
        "slot": robot.slot,
        "parent1_id": robot.parent1_id,
        "parent2_id": robot.parent2_id,
        "genotype": robot.genotype,
        "valid": robot.valid,
        "inherited_speed": robot.inherited_speed,
        "learned_speed": robot.learned_speed,
        "learning_delta": robot.learning_delta,
        "fitness": robot.fitness,
        "unstable": robot.unstable,
        "body": robot.body,
        "inherited_weights": encode_weights(robot.inherited_weights),
        "learned_weights": (
            None if robot.learned_weights is None else encode_weights(robot.learned_weights)
        ),
        "job_seconds": robot.job_seconds,
        "worker": robot.worker,
        "recorded_at": recorded_at,
    }
    values.update(robot.descriptors.as_dict())
    return values


class UnitOfWork:
    """One transaction on the lineage: everything done through it commits together or not at all.

    Obtained from :meth:`LineageStore.transaction` (writes) or :meth:`LineageStore.reading`.
    """

    def __init__(
        self, connection: Connection, clock: Callable[[], datetime], *, writable: bool
    ) -> None:
        self._connection = connection
        self._clock = clock
        self._writable = writable

    def _write(self) -> None:
        # A write inside reading() would be rolled back silently; say so instead.
        if not self._writable:
            raise PermissionError("a reading unit of work cannot write; use store.transaction()")

    # Runs ---------------------------------------------------------------------------------------

    def create_run(
        self,
        *,
        name: str,
        mode: str,
        seed: int,
        config: str,
        config_hash: str,
        batch: str | None = None,
        status: RunStatus = RunStatus.QUEUED,
    ) -> int:
        """Add a run and return its id; ``config`` is the run's JSON configuration text."""
        self._write()
        if not 0 <= seed <= MAX_SEED:
            raise ValueError(f"seed: must be in [0, 2**63), got {seed}")
        json.loads(config)  # fail here, not in a researcher's SQL, if it is not JSON
        now = self._clock()
        result = self._connection.execute(
            insert(_RUNS).values(
                name=name,
                mode=mode,
                seed=seed,
                status=RunStatus(status).value,
                config=config,
                config_hash=config_hash,
                batch=batch,
                evogait_version=evogait.__version__,
                created_at=now,
                started_at=now if status is RunStatus.RUNNING else None,
                finished_at=None,
                attempts=0,
            )
        )
        key = result.inserted_primary_key
        assert key is not None
        return int(key[0])

    def get_run(self, run_id: int) -> RunRecord:
        row = self._connection.execute(select(_RUNS).where(_RUNS.c.run_id == run_id)).first()
        if row is None:
            raise UnknownRunError(f"unknown run {run_id}")
        return _run_record(row)

    def list_runs(
        self, *, status: RunStatus | None = None, batch: str | None = None
    ) -> list[RunRecord]:
        query = select(_RUNS).order_by(_RUNS.c.run_id)
        if status is not None:
            query = query.where(_RUNS.c.status == RunStatus(status).value)
        if batch is not None:
            query = query.where(_RUNS.c.batch == batch)
        return [_run_record(row) for row in self._connection.execute(query)]

    def set_run_status(self, run_id: int, status: RunStatus, *, error: str | None = None) -> None:
        """Move a run to ``status``; a terminal status stamps ``finished_at``, running clears it.

        ``error`` is the reason a run failed (``None`` clears an old one).
        """
        self._write()
        status = RunStatus(status)
        now = self._clock()
        values: dict[str, Any] = {
            "status": status.value,
            "error": error,
            "finished_at": now if status.is_terminal else None,
        }
        if status is RunStatus.RUNNING:
            values["started_at"] = func.coalesce(_RUNS.c.started_at, now)
        self._require_update(update(_RUNS).where(_RUNS.c.run_id == run_id).values(values), run_id)

    def update_run_config(self, run_id: int, *, config: str, config_hash: str) -> None:
        """Replace a run's configuration (a safe change on resume, such as more generations)."""
        self._write()
        json.loads(config)
        statement = (
            update(_RUNS)
            .where(_RUNS.c.run_id == run_id)
            .values(config=config, config_hash=config_hash)
        )
        self._require_update(statement, run_id)

    def _require_update(self, statement: Any, run_id: int) -> None:
        if self._connection.execute(statement).rowcount == 0:
            raise UnknownRunError(f"unknown run {run_id}")

    # Robots and trials -------------------------------------------------------------------------

    def record_robot(self, robot: RobotRecord, trials: Sequence[LearningTrial] = ()) -> bool:
        """Store one robot's job result and its learning trials; ``False`` if already stored.

        A duplicate (same run and robot id) changes nothing, trials included. Trials go in one
        bulk ``executemany``.
        """
        self._write()
        values = _robot_values(robot, self._clock())
        try:
            # RETURNING, not rowcount: it says reliably on both backends whether a row went in.
            inserted = self._connection.execute(
                _insert_ignore(self._connection, _ROBOTS)
                .values(values)
                .returning(_ROBOTS.c.robot_id)
            ).first()
            if inserted is None:
                return False
            if trials:
                rows = [
                    {
                        "run_id": robot.run_id,
                        "robot_id": robot.robot_id,
                        "trial": t.trial,
                        "generation": t.generation,
                        "speed": t.speed,
                        "predicted_speed": t.predicted_speed,
                        "weights": encode_weights(t.weights),
                    }
                    for t in trials
                ]
                self._connection.execute(_insert_ignore(self._connection, _TRIALS), rows)
        except exc.IntegrityError as error:
            raise IntegrityViolationError(
                f"cannot record robot {robot.robot_id} of run {robot.run_id}: "
                f"{describe_error(error, self._connection.engine.url)}"
            ) from None
        return True

    def robot(self, run_id: int, robot_id: int) -> RobotRecord | None:
        found = self.robots(run_id, [robot_id])
        return found[0] if found else None

    def robots(self, run_id: int, robot_ids: Iterable[int]) -> list[RobotRecord]:
        """The recorded robots among ``robot_ids``, by id; ids not recorded are left out."""
        wanted = sorted(set(robot_ids))
        if not wanted:
            return []
        query = (
            select(_ROBOTS)
            .where(_ROBOTS.c.run_id == run_id, _ROBOTS.c.robot_id.in_(wanted))
            .order_by(_ROBOTS.c.robot_id)
        )
        return [_robot_record(row) for row in self._connection.execute(query)]

    def robots_born(self, run_id: int, generation: int) -> list[RobotRecord]:
        """The robots of ``generation`` already recorded (a resumed run reuses them), by slot."""
        query = (
            select(_ROBOTS)
            .where(_ROBOTS.c.run_id == run_id, _ROBOTS.c.born_generation == generation)
            .order_by(_ROBOTS.c.slot)
        )
        return [_robot_record(row) for row in self._connection.execute(query)]

    def trials(self, run_id: int, robot_id: int) -> list[LearningTrial]:
        query = (
            select(_TRIALS)
            .where(_TRIALS.c.run_id == run_id, _TRIALS.c.robot_id == robot_id)
            .order_by(_TRIALS.c.trial)
        )
        return [
            LearningTrial(
                trial=row.trial,
                generation=row.generation,
                speed=row.speed,
                predicted_speed=row.predicted_speed,
                weights=decode_weights(row.weights),
            )
            for row in self._connection.execute(query)
        ]

    # Generations and checkpoints ---------------------------------------------------------------

    def commit_generation(
        self,
        run_id: int,
        generation: int,
        *,
        population: Sequence[int],
        stats: GenerationStats,
        checkpoint: str,
    ) -> bool:
        """Record a generation's survivors, statistics and checkpoint together.

        ``population`` lists the survivors' robot ids in rank order (rank 0 first);
        ``checkpoint`` is the coordinator's opaque state text. ``False`` (and nothing written)
        if this generation was committed before.
        """
        self._write()
        if len(set(population)) != len(population):
            raise ValueError(f"generation {generation}: a robot appears twice in the population")
        now = self._clock()
        try:
            inserted = self._connection.execute(
                _insert_ignore(self._connection, _GENERATIONS)
                .values(
                    run_id=run_id,
                    generation=generation,
                    mean_fitness=stats.mean_fitness,
                    max_fitness=stats.max_fitness,
                    mean_learning_delta=stats.mean_learning_delta,
                    finished_at=now,
                )
                .returning(_GENERATIONS.c.generation)
            ).first()
            if inserted is None:
                return False
            if population:
                self._connection.execute(
                    insert(_POPULATION),
                    [
                        {"run_id": run_id, "generation": generation, "robot_id": r, "rank": rank}
                        for rank, r in enumerate(population)
                    ],
                )
            self._connection.execute(
                insert(_CHECKPOINTS).values(
                    run_id=run_id, generation=generation, state=checkpoint, created_at=now
                )
            )
        except exc.IntegrityError as error:
            raise IntegrityViolationError(
                f"cannot commit generation {generation} of run {run_id}: "
                f"{describe_error(error, self._connection.engine.url)}"
            ) from None
        return True

    def population(self, run_id: int, generation: int) -> list[int]:
        """The survivors of ``generation`` in rank order."""
        query = (
            select(_POPULATION.c.robot_id)
            .where(_POPULATION.c.run_id == run_id, _POPULATION.c.generation == generation)
            .order_by(_POPULATION.c.rank)
        )
        return list(self._connection.execute(query).scalars())

    def generations(self, run_id: int) -> list[GenerationRecord]:
        query = (
            select(_GENERATIONS)
            .where(_GENERATIONS.c.run_id == run_id)
            .order_by(_GENERATIONS.c.generation)
        )
        return [
            GenerationRecord(
                run_id=row.run_id,
                generation=row.generation,
                mean_fitness=row.mean_fitness,
                max_fitness=row.max_fitness,
                mean_learning_delta=row.mean_learning_delta,
                finished_at=row.finished_at,
            )
            for row in self._connection.execute(query)
        ]

    def latest_checkpoint(self, run_id: int) -> Checkpoint | None:
        """The checkpoint of the run's last committed generation; ``None`` before generation 0."""
        query = (
            select(_CHECKPOINTS)
            .where(_CHECKPOINTS.c.run_id == run_id)
            .order_by(_CHECKPOINTS.c.generation.desc())
            .limit(1)
        )
        row = self._connection.execute(query).first()
        if row is None:
            return None
        return Checkpoint(
            run_id=row.run_id, generation=row.generation, state=row.state, created_at=row.created_at
        )

    # Lineage -------------------------------------------------------------------------------------

    def ancestry(self, run_id: int, robot_id: int) -> list[Ancestor]:
        """The robot and all its ancestors, newest first (empty if the robot is unknown)."""
        return queries.ancestry(self._connection, run_id, robot_id)

    def runs_with_robot(self, robot_id: int) -> list[int]:
        return queries.runs_with_robot(self._connection, robot_id)


class LineageStore:
    """A handle on one lineage database; open with :meth:`open`, use as a context manager.

    Each shortcut method (``create_run``, ``record_robot``, ``commit_generation``…) is one
    transaction; :meth:`transaction` groups several writes into one.
    """

    def __init__(
        self, engine: Engine, *, read_only: bool = False, clock: Callable[[], datetime] = utc_now
    ) -> None:
        self._engine = engine
        self._writer = writer(engine)
        self._read_only = read_only
        self._clock = clock

    @classmethod
    def open(
        cls,
        url: str | URL | None = None,
        *,
        create: bool = True,
        read_only: bool = False,
        clock: Callable[[], datetime] = utc_now,
    ) -> Self:
        """Connect to ``url`` (default: ``$EVOGAIT_DATABASE_URL`` or ``sqlite:///evogait.db``).

        A fresh database is created at head when ``create`` (never when ``read_only``); an
        out-of-date one raises :class:`~evogait.lineage.errors.SchemaError` naming the fix.
        """
        parsed = url if isinstance(url, URL) else parse_url(resolve_url(url))
        engine = make_engine(parsed, read_only=read_only)
        try:
            ensure_schema(engine, create=create and not read_only)
        except BaseException:
            engine.dispose()
            raise
        return cls(engine, read_only=read_only, clock=clock)

    @property
    def engine(self) -> Engine:
        return self._engine

    @property
    def url(self) -> str:
        """The database URL with its password masked."""
        return masked(self._engine.url)

    def close(self) -> None:
        self._engine.dispose()

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc_value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()

    @contextmanager
    def transaction(self) -> Iterator[UnitOfWork]:
        """A write unit of work: committed when the block ends, rolled back if it raises."""
        if self._read_only:
            raise PermissionError("this lineage store was opened read-only")
        with connection_errors(self._engine.url), self._writer.begin() as connection:
            yield UnitOfWork(connection, self._clock, writable=True)

    @contextmanager
    def reading(self) -> Iterator[UnitOfWork]:
        """A read-only unit of work: one consistent snapshot for several reads."""
        with connection_errors(self._engine.url), self._engine.connect() as connection:
            yield UnitOfWork(connection, self._clock, writable=False)
            connection.rollback()

    # One-transaction shortcuts ------------------------------------------------------------------

    def create_run(
        self,
        *,
        name: str,
        mode: str,
        seed: int,
        config: str,
        config_hash: str,
        batch: str | None = None,
        status: RunStatus = RunStatus.QUEUED,
    ) -> int:
        with self.transaction() as tx:
            return tx.create_run(
                name=name,
                mode=mode,
                seed=seed,
                config=config,
                config_hash=config_hash,
                batch=batch,
                status=status,
            )

    def get_run(self, run_id: int) -> RunRecord:
        with self.reading() as tx:
            return tx.get_run(run_id)

    def list_runs(
        self, *, status: RunStatus | None = None, batch: str | None = None
    ) -> list[RunRecord]:
        with self.reading() as tx:
            return tx.list_runs(status=status, batch=batch)

    def set_run_status(self, run_id: int, status: RunStatus, *, error: str | None = None) -> None:
        with self.transaction() as tx:
            tx.set_run_status(run_id, status, error=error)

    def update_run_config(self, run_id: int, *, config: str, config_hash: str) -> None:
        with self.transaction() as tx:
            tx.update_run_config(run_id, config=config, config_hash=config_hash)

    def record_robot(self, robot: RobotRecord, trials: Sequence[LearningTrial] = ()) -> bool:
        with self.transaction() as tx:
            return tx.record_robot(robot, trials)

    def robot(self, run_id: int, robot_id: int) -> RobotRecord | None:
        with self.reading() as tx:
            return tx.robot(run_id, robot_id)

    def robots(self, run_id: int, robot_ids: Iterable[int]) -> list[RobotRecord]:
        with self.reading() as tx:
            return tx.robots(run_id, robot_ids)

    def robots_born(self, run_id: int, generation: int) -> list[RobotRecord]:
        with self.reading() as tx:
            return tx.robots_born(run_id, generation)

    def trials(self, run_id: int, robot_id: int) -> list[LearningTrial]:
        with self.reading() as tx:
            return tx.trials(run_id, robot_id)

    def commit_generation(
        self,
        run_id: int,
        generation: int,
        *,
        population: Sequence[int],
        stats: GenerationStats,
        checkpoint: str,
    ) -> bool:
        with self.transaction() as tx:
            return tx.commit_generation(
                run_id, generation, population=population, stats=stats, checkpoint=checkpoint
            )

    def population(self, run_id: int, generation: int) -> list[int]:
        with self.reading() as tx:
            return tx.population(run_id, generation)

    def generations(self, run_id: int) -> list[GenerationRecord]:
        with self.reading() as tx:
            return tx.generations(run_id)

    def latest_checkpoint(self, run_id: int) -> Checkpoint | None:
        with self.reading() as tx:
            return tx.latest_checkpoint(run_id)

    def ancestry(self, run_id: int, robot_id: int) -> list[Ancestor]:
        with self.reading() as tx:
            return tx.ancestry(run_id, robot_id)

    def runs_with_robot(self, robot_id: int) -> list[int]:
        with self.reading() as tx:
            return tx.runs_with_robot(robot_id)
