"""Read queries over the lineage: ancestry (a recursive CTE), ad-hoc read-only SQL, table dumps."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Final

from sqlalchemy import Connection, Engine, Table, and_, or_, select, text

from evogait.lineage.engine import connection_errors, describe_error, is_postgresql
from evogait.lineage.errors import QueryError, ReadOnlyViolationError
from evogait.lineage.models import Base, RobotRow, table_of
from evogait.lineage.records import Ancestor

_ROBOTS: Final = table_of(RobotRow)

# SQLSTATE of PostgreSQL's "cannot execute … in a read-only transaction".
_PG_READ_ONLY_SQLSTATE: Final = "25006"
# SQLite's extended result code family for writes to a read-only (mode=ro/query_only) database.
_SQLITE_READONLY: Final = 8


def ancestry(connection: Connection, run_id: int, robot_id: int) -> list[Ancestor]:
    """The robot and all its ancestors in its run, newest first, each robot once.

    Walks parent links with a recursive CTE. ``UNION`` (not ``UNION ALL``) keeps every ancestor
    once even when it is reached along many paths, so the cost is linear in the ancestors.
    """
    robots = _ROBOTS
    seed = (
        select(robots.c.robot_id, robots.c.parent1_id, robots.c.parent2_id)
        .where(robots.c.run_id == run_id, robots.c.robot_id == robot_id)
        .cte("ancestry", recursive=True)
    )
    parent = robots.alias("parent")
    step = (
        select(parent.c.robot_id, parent.c.parent1_id, parent.c.parent2_id)
        .select_from(parent)
        .join(
            seed,
            and_(
                parent.c.run_id == run_id,
                or_(parent.c.robot_id == seed.c.parent1_id, parent.c.robot_id == seed.c.parent2_id),
            ),
        )
    )
    tree = seed.union(step)
    query = (
        select(
            robots.c.robot_id,
            robots.c.born_generation,
            robots.c.parent1_id,
            robots.c.parent2_id,
            robots.c.valid,
            robots.c.fitness,
            robots.c.inherited_speed,
            robots.c.learned_speed,
        )
        .join(tree, and_(robots.c.run_id == run_id, robots.c.robot_id == tree.c.robot_id))
        .order_by(robots.c.robot_id.desc())
    )
    return [
        Ancestor(
            robot_id=row.robot_id,
            born_generation=row.born_generation,
            parent1_id=row.parent1_id,
            parent2_id=row.parent2_id,
            valid=bool(row.valid),
            fitness=row.fitness,
            inherited_speed=row.inherited_speed,
            learned_speed=row.learned_speed,
        )
        for row in connection.execute(query)
    ]


def runs_with_robot(connection: Connection, robot_id: int) -> list[int]:
    """The runs that hold a robot with this id (robot ids are per run)."""
    query = (
        select(_ROBOTS.c.run_id).where(_ROBOTS.c.robot_id == robot_id).order_by(_ROBOTS.c.run_id)
    )
    return list(connection.execute(query).scalars())


@dataclass(frozen=True, slots=True)
class QueryResult:
    columns: tuple[str, ...]
    rows: list[tuple[Any, ...]]


def _is_write_refusal(error: BaseException) -> bool:
    if getattr(error, "sqlstate", None) == _PG_READ_ONLY_SQLSTATE:
        return True
    code = getattr(error, "sqlite_errorcode", None)
    return isinstance(code, int) and code & 0xFF == _SQLITE_READONLY


@dataclass(frozen=True, slots=True)
class QueryStream:
    """A running read-only statement: its column names and its rows, ``batch_rows`` at a time."""

    columns: tuple[str, ...]
    batches: Iterator[list[tuple[Any, ...]]]


def _refusal(error: BaseException, engine: Engine) -> Exception:
    message = describe_error(error, engine.url)
    if _is_write_refusal(error):
        return ReadOnlyViolationError(
            f"sql is read-only and the statement tried to write: {message}"
        )
    return QueryError(f"sql: {message}")


@contextmanager
def stream_read_only(engine: Engine, sql: str, batch_rows: int = 10_000) -> Iterator[QueryStream]:
    """Run one user statement on ``engine`` (a read-only engine); its rows are fetched lazily.

    The connection refuses writes (see :func:`evogait.lineage.engine.make_engine`); a statement
    that tries one raises :class:`ReadOnlyViolationError`, any other failure :class:`QueryError`.
    Exactly one statement runs: SQLite's driver refuses several, and on PostgreSQL the statement
    is sent as a prepared statement, which cannot hold two — so ``COMMIT; DELETE …`` cannot end
    the read-only transaction and write after it. Nothing is ever committed.
    """
    with connection_errors(engine.url), engine.connect() as connection:
        postgres = is_postgresql(connection)
        if postgres:
            # The engine's begin hook has already done this; explicit because it is the guarantee.
            connection.execute(text("SET TRANSACTION READ ONLY"))
        dbapi_error: type[Exception] = connection.dialect.loaded_dbapi.Error
        driver_connection = connection.connection.driver_connection
        assert driver_connection is not None
        cursor = driver_connection.cursor()
        try:
            try:
                if postgres:
                    cursor.execute(sql, prepare=True)
                else:
                    cursor.execute(sql)
            except dbapi_error as error:
                raise _refusal(error, engine) from None
            description = cursor.description

            def batches() -> Iterator[list[tuple[Any, ...]]]:
                if not description:
                    return
                while True:
                    try:
                        rows = cursor.fetchmany(batch_rows)
                    except dbapi_error as error:
                        raise _refusal(error, engine) from None
                    if not rows:
                        return
                    yield [tuple(row) for row in rows]

            columns = tuple(str(c[0]) for c in description) if description else ()
            yield QueryStream(columns=columns, batches=batches())
        finally:
            cursor.close()
            connection.rollback()


def run_read_only(engine: Engine, sql: str) -> QueryResult:
    """:func:`stream_read_only`, with every row fetched into a list."""
    with stream_read_only(engine, sql) as stream:
        rows = [row for batch in stream.batches for row in batch]
        return QueryResult(columns=stream.columns, rows=rows)


def public_table(name: str) -> Table:
    table = Base.metadata.tables[name]
    assert isinstance(table, Table)
    return table


def table_batches(
    connection: Connection, table_name: str, run_id: int, batch_rows: int = 20_000
) -> Iterator[tuple[Sequence[str], list[tuple[Any, ...]]]]:
    """A run's rows of a public table in primary-key order, ``batch_rows`` at a time.

    Yields (column names, rows); streamed, so a paper-scale ``learning_trials`` table is never
    held in memory at once.
    """
    table = public_table(table_name)
    columns = [column.name for column in table.columns]
    query = (
        select(table)
        .where(table.c.run_id == run_id)
        .order_by(*table.primary_key.columns)
        .execution_options(yield_per=batch_rows)
    )
    result = connection.execute(query)
    for partition in result.partitions():
        yield columns, [tuple(row) for row in partition]
