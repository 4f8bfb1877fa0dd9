"""Fixtures for the lineage tests: every database test runs on SQLite and on the real PostgreSQL.

PostgreSQL tests are isolated in a fresh schema (created and dropped here), because other test
runs may share the server. When the server is down it is started; under CI (``CI=true``) a
server that cannot be reached fails the tests instead of skipping them.
"""

from __future__ import annotations

import os
import subprocess
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from sqlalchemy import create_engine, text
from sqlalchemy.engine import URL, make_url

from evogait.lineage import LineageStore
from evogait.lineage.models import Base

POSTGRES_URL_ENV = "EVOGAIT_TEST_POSTGRES_URL"
DEFAULT_POSTGRES_URL = "postgresql+psycopg://postgres@127.0.0.1:5432/test"

BACKENDS = ["sqlite", pytest.param("postgresql", marks=pytest.mark.postgres)]


def postgres_base_url() -> URL:
    return make_url(os.environ.get(POSTGRES_URL_ENV, DEFAULT_POSTGRES_URL))


def _postgres_error(url: URL) -> str | None:
    engine = create_engine(url, connect_args={"connect_timeout": 5})
    try:
        with engine.connect() as connection:
            connection.execute(text("SELECT 1"))
        return None
    except Exception as error:
        return str(error).splitlines()[0]
    finally:
        engine.dispose()


def _start_postgres() -> None:
    versions = sorted(os.listdir("/etc/postgresql")) if os.path.isdir("/etc/postgresql") else []
    if versions:
        subprocess.run(
            ["pg_ctlcluster", "--skip-systemctl-redirect", versions[-1], "main", "start"],
            check=False,
            capture_output=True,
            timeout=60,
        )


@pytest.fixture(scope="session")
def postgres_url() -> URL:
    """The test server's URL, after starting the server if it was down."""
    url = postgres_base_url()
    error = _postgres_error(url)
    if error is not None:
        _start_postgres()
        error = _postgres_error(url)
    if error is not None:
        message = f"PostgreSQL at {url.render_as_string(hide_password=True)}: {error}"
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(message)
        pytest.skip(message)
    return url


class PostgresSchemas:
    """Creates throw-away schemas on the test server and drops them afterwards."""

    def __init__(self, base: URL) -> None:
        self.base = base
        self.created: list[str] = []

    def new(self) -> str:
        schema = f"evogait_test_{uuid.uuid4().hex[:12]}"
        engine = create_engine(self.base)
        with engine.begin() as connection:
            connection.execute(text(f'CREATE SCHEMA "{schema}"'))
        engine.dispose()
        self.created.append(schema)
        return self.base.update_query_dict({"options": f"-csearch_path={schema}"}).render_as_string(
            hide_password=False
        )

    def drop_all(self) -> None:
        engine = create_engine(self.base)
        with engine.begin() as connection:
            for schema in self.created:
                connection.execute(text(f'DROP SCHEMA IF EXISTS "{schema}" CASCADE'))
        engine.dispose()
        self.created.clear()


@pytest.fixture
def fresh_url(
    backend: str, request: pytest.FixtureRequest, tmp_path: Path
) -> Iterator[Callable[[], str]]:
    """A factory of URLs of new, empty databases of the test's backend."""
    if backend == "sqlite":
        counter = iter(range(1_000_000))
        yield lambda: f"sqlite:///{tmp_path / f'lineage-{next(counter)}.db'}"
        return
    schemas = PostgresSchemas(request.getfixturevalue("postgres_url"))
    try:
        yield schemas.new
    finally:
        schemas.drop_all()


@pytest.fixture(scope="session")
def sqlite_database(tmp_path_factory: pytest.TempPathFactory) -> str:
    url = f"sqlite:///{tmp_path_factory.mktemp('lineage') / 'contract.db'}"
    LineageStore.open(url).close()
    return url


@pytest.fixture(scope="session")
def postgresql_database(postgres_url: URL) -> Iterator[str]:
    schemas = PostgresSchemas(postgres_url)
    url = schemas.new()
    LineageStore.open(url).close()
    yield url
    schemas.drop_all()


def _empty(store: LineageStore) -> None:
    # Children before parents; deleting runs alone would do through ON DELETE CASCADE, but an
    # explicit order does not depend on it.
    with store.engine.begin() as connection:
        for table in reversed(Base.metadata.sorted_tables):
            connection.execute(table.delete())


@pytest.fixture(params=BACKENDS)
def backend(request: pytest.FixtureRequest) -> str:
    return str(request.param)


@pytest.fixture
def database_url(request: pytest.FixtureRequest, backend: str) -> str:
    """A migrated, empty database of the test's backend."""
    return str(request.getfixturevalue(f"{backend}_database"))


@pytest.fixture
def store(database_url: str) -> Iterator[LineageStore]:
    opened = LineageStore.open(database_url)
    _empty(opened)
    try:
        yield opened
    finally:
        opened.close()
