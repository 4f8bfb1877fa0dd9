"""Database URLs and engines: parsing, password masking, SQLite pragmas, read-only connections.

Only two backends are supported: SQLite (one file; WAL, busy timeout and foreign keys on every
connection) and PostgreSQL through psycopg 3. Every message built here masks the password.
"""

from __future__ import annotations

import os
import re
import sqlite3
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Final
from urllib.parse import quote

from sqlalchemy import Engine, create_engine, event, exc
from sqlalchemy.engine import URL, Connection, make_url
from sqlalchemy.pool import ConnectionPoolEntry, StaticPool

from evogait.lineage.errors import DatabaseUnavailableError, DatabaseURLError

#: The environment variable that overrides the default database (``--db`` overrides both).
DATABASE_URL_ENV: Final = "EVOGAIT_DATABASE_URL"
#: A SQLite file in the working directory: the laptop default.
DEFAULT_DATABASE_URL: Final = "sqlite:///evogait.db"

#: How long a SQLite connection waits for another process's write lock before failing (s).
SQLITE_BUSY_TIMEOUT_S: Final = 60.0
#: How long a PostgreSQL connection attempt may take before it counts as unreachable (s).
POSTGRES_CONNECT_TIMEOUT_S: Final = 10

#: Execution option read by the SQLite ``begin`` hook: the statement that opens a transaction.
SQLITE_BEGIN_OPTION: Final = "evogait_sqlite_begin"

_URL_HELP: Final = (
    "expected sqlite:///FILE or postgresql+psycopg://USER:PASSWORD@HOST:PORT/DATABASE"
)
# user:password@ inside a URL that could not even be parsed, so that it can still be masked.
_CREDENTIALS = re.compile(r"(?P<head>://[^:/@?#]*):(?P<password>[^@/?#]*)@")


def resolve_url(value: str | None, environ: Mapping[str, str] | None = None) -> str:
    """The URL to use: ``value`` (``--db``), else ``$EVOGAIT_DATABASE_URL``, else the default."""
    if value:
        return value
    env = os.environ if environ is None else environ
    return env.get(DATABASE_URL_ENV) or DEFAULT_DATABASE_URL


def mask_text(text: str) -> str:
    """Hide the password of a URL given as raw text (used when the text does not even parse)."""
    return _CREDENTIALS.sub(lambda m: f"{m['head']}:***@", text)


def masked(url: URL | str) -> str:
    """The URL as text with its password replaced by ``***``, safe to print or log."""
    if isinstance(url, URL):
        return url.render_as_string(hide_password=True)
    return mask_text(url)


def parse_url(text: str) -> URL:
    """Parse and normalise a database URL; raises :class:`DatabaseURLError` with a masked message.

    ``postgresql://`` and ``postgres://`` mean psycopg 3 (the only PostgreSQL driver installed).
    """
    try:
        url = make_url(text)
    except (exc.ArgumentError, ValueError) as error:
        # make_url's message repeats the raw text; ours masks it.
        raise DatabaseURLError(
            f"malformed database URL {mask_text(text)!r} ({_URL_HELP})"
        ) from error
    backend = url.get_backend_name()
    if backend in ("postgresql", "postgres"):
        if url.drivername in ("postgresql", "postgres"):
            url = url.set(drivername="postgresql+psycopg")
        elif url.get_driver_name() != "psycopg":
            raise DatabaseURLError(
                f"database URL {masked(url)!r}: PostgreSQL is used through psycopg 3; "
                "write postgresql+psycopg://…"
            )
    elif backend == "sqlite":
        if url.get_driver_name() not in ("pysqlite", ""):
            raise DatabaseURLError(f"database URL {masked(url)!r}: use sqlite:///FILE")
    else:
        raise DatabaseURLError(
            f"database URL {masked(url)!r}: unsupported backend {backend!r} ({_URL_HELP})"
        )
    return url


def sqlite_file(url: URL) -> Path | None:
    """The absolute path of a SQLite URL's file; ``None`` for an in-memory database."""
    database = url.database
    if url.get_backend_name() != "sqlite" or not database or database == ":memory:":
        return None
    if database.startswith("file:"):
        database = database.removeprefix("file:").split("?", 1)[0]
    return Path(database).expanduser().resolve()


def is_sqlite(bind: Engine | Connection) -> bool:
    return bind.dialect.name == "sqlite"


def is_postgresql(bind: Engine | Connection) -> bool:
    return bind.dialect.name == "postgresql"


def _one_line(error: BaseException, url: URL) -> str:
    """The driver's message on one line, with the password scrubbed even if the driver echoes it."""
    detail = str(getattr(error, "orig", None) or error)
    lines = [line.strip() for line in detail.splitlines() if line.strip()]
    # SQLAlchemy appends "(Background on this error at: …)"; it is noise on a one-line message.
    lines = [line for line in lines if not line.startswith("(Background on this error")]
    text = "; ".join(lines) or type(error).__name__
    if url.password:
        # Drivers do not echo passwords, but never trust that; as a whole token only, so a
        # one-letter password does not mangle every word containing that letter.
        secret = re.escape(str(url.password))
        text = re.sub(rf"(?<![\w]){secret}(?![\w])", "***", text)
    return mask_text(text)


@contextmanager
def connection_errors(url: URL) -> Iterator[None]:
    """Turn driver errors about reaching the database into :class:`DatabaseUnavailableError`."""
    try:
        yield
    except (exc.OperationalError, exc.InterfaceError) as error:
        raise DatabaseUnavailableError(
            f"cannot use database {masked(url)}: {_one_line(error, url)}"
        ) from None


def describe_error(error: BaseException, url: URL) -> str:
    """A driver error as one masked line (for statement errors shown to the user)."""
    return _one_line(error, url)


def _switch_to_wal(cursor: sqlite3.Cursor, timeout_s: float) -> None:
    """``PRAGMA journal_mode = WAL``, retried while another connection holds the file.

    The switch needs an exclusive lock, and when two processes open a fresh file at the same
    instant SQLite answers one of them "database is locked" at once, without waiting on the
    busy timeout (it would deadlock otherwise); so we wait here, up to the same timeout.
    """
    deadline = time.monotonic() + timeout_s
    pause_s = 0.01
    while True:
        try:
            cursor.execute("PRAGMA journal_mode = WAL")
            return
        except sqlite3.OperationalError as error:
            if "locked" not in str(error) or time.monotonic() + pause_s > deadline:
                raise
            time.sleep(pause_s)
            pause_s = min(2 * pause_s, 0.5)


def _install_sqlite_hooks(engine: Engine, *, read_only: bool, busy_timeout_s: float) -> None:
    @event.listens_for(engine, "connect")
    def _on_connect(dbapi_connection: sqlite3.Connection, _record: ConnectionPoolEntry) -> None:
        # pysqlite's own transaction handling never BEGINs before DDL, so a migration would
        # half-apply on failure and two first starts could interleave; we emit BEGIN ourselves.
        dbapi_connection.isolation_level = None
        cursor = dbapi_connection.cursor()
        try:
            # The busy timeout first: the journal-mode switch below may wait for a lock.
            cursor.execute(f"PRAGMA busy_timeout = {int(busy_timeout_s * 1000)}")
            cursor.execute("PRAGMA foreign_keys = ON")
            if read_only:
                # Belt and braces beside mode=ro: no write even to an ATTACHed database.
                cursor.execute("PRAGMA query_only = ON")
            else:
                # Persistent in the file; readers then never block the coordinator's writes.
                _switch_to_wal(cursor, busy_timeout_s)
        finally:
            cursor.close()

    @event.listens_for(engine, "begin")
    def _on_begin(connection: Connection) -> None:
        begin = connection.get_execution_options().get(SQLITE_BEGIN_OPTION, "BEGIN")
        connection.exec_driver_sql(str(begin))


def _install_postgres_read_only_hook(engine: Engine) -> None:
    @event.listens_for(engine, "begin")
    def _on_begin(connection: Connection) -> None:
        # The first statement of every transaction on this engine: the server refuses writes.
        connection.exec_driver_sql("SET TRANSACTION READ ONLY")


def _read_only_sqlite_url(url: URL, path: Path) -> URL:
    if not path.exists():
        raise DatabaseUnavailableError(
            f"no database file {path} (create it with `evogait db upgrade`)"
        )
    return url.set(
        drivername="sqlite+pysqlite",
        database=f"file:{quote(str(path))}",
        query={"mode": "ro", "uri": "true"},
    )


def make_engine(
    url: URL | str, *, read_only: bool = False, busy_timeout_s: float = SQLITE_BUSY_TIMEOUT_S
) -> Engine:
    """An engine for ``url`` with evogait's connection settings.

    ``read_only`` engines refuse every write: SQLite opens the file with ``mode=ro`` (and
    ``query_only``); PostgreSQL starts each transaction with ``SET TRANSACTION READ ONLY``.
    ``busy_timeout_s`` is SQLite's wait for another process's lock, in seconds.
    """
    parsed = parse_url(url) if isinstance(url, str) else url
    kwargs: dict[str, Any] = {}
    if parsed.get_backend_name() == "sqlite":
        path = sqlite_file(parsed)
        if path is None:
            if read_only:
                raise DatabaseURLError("an in-memory SQLite database cannot be opened read-only")
            # One shared connection, or every checkout would see a different empty database.
            kwargs["poolclass"] = StaticPool
            kwargs["connect_args"] = {"check_same_thread": False}
        elif read_only:
            parsed = _read_only_sqlite_url(parsed, path)
        else:
            # Create the file's folder rather than fail with SQLite's vague "unable to open".
            path.parent.mkdir(parents=True, exist_ok=True)
        engine = create_engine(parsed, **kwargs)
        _install_sqlite_hooks(engine, read_only=read_only, busy_timeout_s=busy_timeout_s)
        return engine
    try:
        engine = create_engine(
            parsed,
            pool_pre_ping=True,
            connect_args={"connect_timeout": POSTGRES_CONNECT_TIMEOUT_S},
        )
    except (exc.ArgumentError, ImportError) as error:
        raise DatabaseURLError(f"database URL {masked(parsed)!r}: {error}") from None
    if read_only:
        _install_postgres_read_only_hook(engine)
    return engine


def writer(engine: Engine) -> Engine:
    """The same engine whose SQLite transactions take the write lock when they begin.

    A deferred SQLite transaction that reads and then writes fails at once with "database is
    locked" if another connection wrote in between; ``BEGIN IMMEDIATE`` waits for the lock instead
    (up to the busy timeout). PostgreSQL ignores the option.
    """
    return engine.execution_options(**{SQLITE_BEGIN_OPTION: "BEGIN IMMEDIATE"})
