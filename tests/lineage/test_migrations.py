"""Migrations on both backends: fresh → head, drift between models and migrations, refusals,
sharing a database with other tools, and two processes starting on a fresh database at once."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from sqlalchemy import Column, Integer, MetaData, String, Table, inspect, text

from evogait.lineage import LineageStore, SchemaError
from evogait.lineage.engine import make_engine
from evogait.lineage.migrate import (
    VERSION_TABLE,
    current_revision,
    downgrade,
    ensure_schema,
    head_revision,
    migrations_dir,
    upgrade,
)
from evogait.lineage.models import PUBLIC_TABLES, PUBLIC_VIEWS, Base

REPO = Path(__file__).resolve().parents[2]

SECOND_REVISION = '''
"""A later migration, as a newer evogait would ship it."""

import sqlalchemy as sa
from alembic import op

revision = "9999"
down_revision = "{head}"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("runs") as batch:
        batch.add_column(sa.Column("note", sa.Text(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("runs") as batch:
        batch.drop_column("note")
'''


def diff_against(url: str, metadata: MetaData) -> list[object]:
    engine = make_engine(url)
    try:
        with engine.connect() as connection:
            context = MigrationContext.configure(
                connection,
                opts={
                    "version_table": VERSION_TABLE,
                    "compare_type": True,
                    "include_name": lambda name, kind, _parents: (
                        kind != "table" or name in metadata.tables
                    ),
                },
            )
            return list(compare_metadata(context, metadata))
    finally:
        engine.dispose()


def newer_scripts(tmp_path: Path) -> Path:
    """A copy of the migrations with one more revision on top (what a newer evogait ships)."""
    scripts = tmp_path / "migrations"
    shutil.copytree(migrations_dir(), scripts, ignore=shutil.ignore_patterns("__pycache__"))
    (scripts / "versions" / "9999_note.py").write_text(
        SECOND_REVISION.format(head=head_revision()), encoding="utf-8"
    )
    return scripts


def table_names(url: str) -> set[str]:
    engine = make_engine(url)
    try:
        with engine.connect() as connection:
            inspector = inspect(connection)
            return set(inspector.get_table_names()) | set(inspector.get_view_names())
    finally:
        engine.dispose()


def test_fresh_database_is_created_at_head(fresh_url: Callable[[], str]) -> None:
    url = fresh_url()
    with LineageStore.open(url) as store, store.engine.connect() as connection:
        assert current_revision(connection) == head_revision()
    assert {*PUBLIC_TABLES, *PUBLIC_VIEWS, "checkpoints", VERSION_TABLE} <= table_names(url)
    assert "alembic_version" not in table_names(url)  # evogait's own version table only


def test_models_match_the_migrations(fresh_url: Callable[[], str]) -> None:
    url = fresh_url()
    LineageStore.open(url).close()
    assert diff_against(url, Base.metadata) == []


def test_drift_check_sees_a_model_change(fresh_url: Callable[[], str]) -> None:
    """The check above can fail: a column added to the models and not migrated is a diff."""
    url = fresh_url()
    LineageStore.open(url).close()
    drifted = MetaData()
    for table in Base.metadata.tables.values():
        table.to_metadata(drifted)
    Table("robots", drifted, Column("new_descriptor", Integer), extend_existing=True)
    Table("generations", drifted, Column("mean_fitness", String(10)), extend_existing=True)
    changes = repr(diff_against(url, drifted))
    assert "add_column" in changes and "new_descriptor" in changes
    assert "modify_type" in changes and "mean_fitness" in changes


def test_downgrade_to_base_and_back(fresh_url: Callable[[], str]) -> None:
    url = fresh_url()
    engine = make_engine(url)
    try:
        assert upgrade(engine) == (None, head_revision())
        downgrade(engine, "base")
        assert table_names(url) == {VERSION_TABLE}
        assert upgrade(engine) == (None, head_revision())
        assert upgrade(engine) == (head_revision(), head_revision())  # a no-op at head
    finally:
        engine.dispose()
    assert diff_against(url, Base.metadata) == []


def test_out_of_date_database_is_refused_with_the_fix(
    fresh_url: Callable[[], str], tmp_path: Path
) -> None:
    url = fresh_url()
    LineageStore.open(url).close()  # made by this evogait, at its head
    scripts = newer_scripts(tmp_path)
    engine = make_engine(url)
    try:
        with pytest.raises(SchemaError) as refused:
            ensure_schema(engine, script_location=scripts)
        message = str(refused.value)
        assert "\n" not in message and "run `evogait db upgrade`" in message
        assert repr(head_revision()) in message and "'9999'" in message
        assert upgrade(engine, script_location=scripts) == (head_revision(), "9999")
        assert ensure_schema(engine, script_location=scripts) == "9999"
        columns = {c["name"] for c in inspect(engine).get_columns("runs")}
        assert "note" in columns
        # And the other way round: this evogait meets a database from a newer one.
        with pytest.raises(SchemaError, match="newer evogait"):
            ensure_schema(engine)
    finally:
        engine.dispose()


def test_database_without_version_table_is_refused(fresh_url: Callable[[], str]) -> None:
    url = fresh_url()
    engine = make_engine(url)
    try:
        Base.metadata.create_all(engine)  # evogait's tables, but not made by its migrations
        with pytest.raises(SchemaError, match="not made by evogait's migrations"):
            ensure_schema(engine)
    finally:
        engine.dispose()


def test_shares_a_database_with_another_tool(fresh_url: Callable[[], str]) -> None:
    url = fresh_url()
    engine = make_engine(url)
    try:
        with engine.begin() as connection:
            connection.execute(text("CREATE TABLE alembic_version (version_num VARCHAR(32))"))
            connection.execute(text("INSERT INTO alembic_version VALUES ('their_rev_42')"))
            connection.execute(text("CREATE TABLE their_table (id INTEGER PRIMARY KEY)"))
        assert ensure_schema(engine) == head_revision()
        with engine.connect() as connection:
            theirs = connection.execute(text("SELECT version_num FROM alembic_version")).all()
        assert theirs == [("their_rev_42",)]
        assert "their_table" in table_names(url)
        assert diff_against(url, Base.metadata) == []
    finally:
        engine.dispose()


def test_read_only_open_of_a_fresh_database_is_refused(fresh_url: Callable[[], str]) -> None:
    url = fresh_url()
    engine = make_engine(url)
    try:
        with pytest.raises(SchemaError, match="no evogait schema: run `evogait db upgrade`"):
            ensure_schema(engine, create=False)
    finally:
        engine.dispose()


# Each process waits for the go signal, then opens the fresh database (creating it at head) and
# queues one run; both must succeed and the schema must exist once.
FIRST_START = textwrap.dedent(
    """
    import sys, time
    from pathlib import Path
    from evogait.lineage import LineageStore

    url, ready, go = sys.argv[1], Path(sys.argv[2]), Path(sys.argv[3])
    ready.touch()
    while not go.exists():
        time.sleep(0.001)
    with LineageStore.open(url) as store:
        print(store.create_run(name="r", mode="evolution", seed=1, config="{}", config_hash="h"))
    """
)


def test_two_processes_starting_on_a_fresh_database(
    fresh_url: Callable[[], str], tmp_path: Path
) -> None:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO / "platform")])}
    for attempt in range(2):
        url = fresh_url()
        go = tmp_path / f"go-{attempt}"
        ready = [tmp_path / f"ready-{attempt}-{i}" for i in range(2)]
        processes = [
            subprocess.Popen(
                [sys.executable, "-c", FIRST_START, url, str(ready[i]), str(go)],
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
                env=env,
            )
            for i in range(2)
        ]
        deadline = time.monotonic() + 60
        while not all(r.exists() for r in ready) and time.monotonic() < deadline:
            time.sleep(0.01)
        go.touch()
        outputs = [p.communicate(timeout=120) for p in processes]
        for process, (_, err) in zip(processes, outputs, strict=True):
            assert process.returncode == 0, err
        run_ids = sorted(int(out.strip()) for out, _ in outputs)
        assert run_ids == [1, 2]
        engine = make_engine(url)
        try:
            with engine.connect() as connection:
                versions = connection.execute(text(f"SELECT * FROM {VERSION_TABLE}")).all()
                runs = connection.execute(text("SELECT COUNT(*) FROM runs")).scalar_one()
            assert versions == [(head_revision(),)] and runs == 2
        finally:
            engine.dispose()
        assert diff_against(url, Base.metadata) == []
