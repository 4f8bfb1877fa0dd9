"""Schema migrations: locate the Alembic scripts, create a fresh database at head, refuse old ones.

evogait keeps its Alembic version in its own table (``evogait_alembic_version``) so that the
lineage can share a database with other tools' tables and migrations. Every migration runs in
one transaction holding a lock (PostgreSQL advisory lock; SQLite write lock), so two processes
starting on a fresh database at once create the schema exactly once.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Final

from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from alembic.util.exc import CommandError
from sqlalchemy import Connection, Engine, inspect, text

from evogait.lineage.engine import connection_errors, is_postgresql, masked, writer
from evogait.lineage.errors import SchemaError
from evogait.lineage.models import Base

#: Alembic's version table for evogait alone (not the shared default ``alembic_version``).
VERSION_TABLE: Final = "evogait_alembic_version"
#: Key of the PostgreSQL advisory lock held while migrating (the bytes of "evogait" as an int).
ADVISORY_LOCK_KEY: Final = int.from_bytes(b"evogait", "big")
#: The fix printed with every refusal of an out-of-date database.
UPGRADE_FIX: Final = "run `evogait db upgrade`"


def migrations_dir() -> Path:
    """The Alembic script folder: inside the installed package, else the source tree's top level.

    A wheel ships the top-level ``migrations/`` as ``evogait/migrations``; in a checkout (and an
    editable install) it is ``migrations/`` beside ``platform/``.
    """
    package_root = Path(__file__).resolve().parent.parent  # .../evogait
    for candidate in (package_root / "migrations", package_root.parent.parent / "migrations"):
        if (candidate / "env.py").is_file():
            return candidate
    raise SchemaError(f"evogait's migration scripts are missing (looked beside {package_root})")


def alembic_config(
    connection: Connection | None = None, script_location: Path | None = None
) -> Config:
    """A programmatic Alembic configuration (no alembic.ini) bound to ``connection``."""
    config = Config()
    config.set_main_option("script_location", str(script_location or migrations_dir()))
    # env.py uses this connection (and its open transaction) instead of making an engine.
    config.attributes["connection"] = connection
    return config


def script_directory(script_location: Path | None = None) -> ScriptDirectory:
    return ScriptDirectory.from_config(alembic_config(script_location=script_location))


def head_revision(script_location: Path | None = None) -> str:
    """The newest revision this evogait ships."""
    head = script_directory(script_location).get_current_head()
    if head is None:
        raise SchemaError("evogait ships no migration")
    return head


def current_revision(connection: Connection) -> str | None:
    """The database's revision in evogait's version table; ``None`` if it has none."""
    context = MigrationContext.configure(connection, opts={"version_table": VERSION_TABLE})
    return context.get_current_revision()


@dataclass(frozen=True, slots=True)
class SchemaState:
    """What a database holds: evogait's revision (or none) and whether any evogait table exists."""

    revision: str | None
    has_tables: bool

    @property
    def is_fresh(self) -> bool:
        return self.revision is None and not self.has_tables


def schema_state(connection: Connection) -> SchemaState:
    existing = set(inspect(connection).get_table_names())
    return SchemaState(
        revision=current_revision(connection),
        has_tables=bool(existing & set(Base.metadata.tables)),
    )


def _check_known(
    state: SchemaState, connection: Connection, script: ScriptDirectory, head: str
) -> None:
    where = masked(connection.engine.url)
    if state.revision is None:
        if state.has_tables:
            raise SchemaError(
                f"database {where} has evogait tables but no {VERSION_TABLE} table: it was not "
                "made by evogait's migrations; use an empty database"
            )
        return
    try:
        script.get_revision(state.revision)
    except CommandError:
        raise SchemaError(
            f"database {where} has schema revision {state.revision!r}, unknown to evogait "
            f"(head {head!r}): it was written by a newer evogait; upgrade evogait"
        ) from None


def _lock(connection: Connection) -> None:
    """Serialise migrations of this database until the current transaction ends.

    SQLite needs nothing here: the transaction was opened with ``BEGIN IMMEDIATE`` (see
    :func:`evogait.lineage.engine.writer`), which already holds the database's write lock.
    """
    if is_postgresql(connection):
        connection.execute(text("SELECT pg_advisory_xact_lock(:key)"), {"key": ADVISORY_LOCK_KEY})


def upgrade(
    engine: Engine, revision: str = "head", *, script_location: Path | None = None
) -> tuple[str | None, str | None]:
    """Migrate the database to ``revision`` in one locked transaction; returns (before, after)."""
    script = script_directory(script_location)
    head = head_revision(script_location)
    with connection_errors(engine.url), writer(engine).connect() as connection:
        with connection.begin():
            _lock(connection)
            state = schema_state(connection)
            _check_known(state, connection, script, head)
            command.upgrade(alembic_config(connection, script_location), revision)
            after = current_revision(connection)
        return state.revision, after


def downgrade(engine: Engine, revision: str, *, script_location: Path | None = None) -> None:
    """Migrate down to ``revision`` (``"base"`` drops everything evogait made)."""
    with connection_errors(engine.url), writer(engine).connect() as connection, connection.begin():
        _lock(connection)
        command.downgrade(alembic_config(connection, script_location), revision)


def stamp(engine: Engine, revision: str, *, script_location: Path | None = None) -> None:
    """Record ``revision`` as the database's without running anything (tests and repairs)."""
    with connection_errors(engine.url), writer(engine).connect() as connection, connection.begin():
        _lock(connection)
        command.stamp(alembic_config(connection, script_location), revision, purge=True)


def ensure_schema(
    engine: Engine, *, create: bool = True, script_location: Path | None = None
) -> str:
    """Make sure the database is at head before the store uses it; returns the head revision.

    A fresh database (no evogait revision, no evogait table) is created at head when ``create``;
    an older one is refused with the one-line fix; a newer or foreign one is refused.
    """
    script = script_directory(script_location)
    head = head_revision(script_location)
    with connection_errors(engine.url), engine.connect() as connection:
        state = schema_state(connection)
        _check_known(state, connection, script, head)
    where = masked(engine.url)
    if state.is_fresh:
        if not create:
            raise SchemaError(f"database {where} has no evogait schema: {UPGRADE_FIX}")
        # Another process may be creating it right now; upgrade() re-checks under the lock.
        upgrade(engine, script_location=script_location)
        return head
    if state.revision != head:
        raise SchemaError(
            f"database {where} is at schema revision {state.revision!r} but this evogait needs "
            f"{head!r}: {UPGRADE_FIX}"
        )
    return head
