"""Alembic environment for evogait's lineage schema.

evogait runs migrations programmatically (``evogait.lineage.migrate``): it passes an open
connection, inside a transaction that holds the migration lock, in ``config.attributes``. Run by
the ``alembic`` command instead, this file makes its own engine from ``sqlalchemy.url`` or
``$EVOGAIT_DATABASE_URL``.
"""

from __future__ import annotations

from typing import Any, Literal

from alembic import context
from alembic.autogenerate.api import AutogenContext
from sqlalchemy import Connection

from evogait.lineage.engine import make_engine, resolve_url, writer
from evogait.lineage.migrate import VERSION_TABLE
from evogait.lineage.models import Base
from evogait.lineage.types import PortableFloat, UTCDateTime

config = context.config
target_metadata = Base.metadata


def include_name(name: str | None, type_: str, parent_names: object) -> bool:
    """Autogenerate looks at evogait's tables only: the database may hold other tools' tables."""
    if type_ == "table":
        return name in target_metadata.tables
    return True


def render_item(kind: str, item: Any, _context: AutogenContext) -> str | Literal[False]:
    """Autogenerate writes the application's column types as plain SQLAlchemy types, so that a
    migration never imports evogait (it must keep working when the application changes)."""
    if kind == "type" and isinstance(item, PortableFloat):
        return "sa.Double()"
    if kind == "type" and isinstance(item, UTCDateTime):
        return "sa.DateTime(timezone=True)"
    return False


def configure(connection: Connection) -> None:
    context.configure(
        connection=connection,
        target_metadata=target_metadata,
        version_table=VERSION_TABLE,
        include_name=include_name,
        compare_type=True,
        render_item=render_item,
        # SQLite alters tables by copying them; batch mode does that for later migrations.
        render_as_batch=connection.dialect.name == "sqlite",
    )


def run_migrations_offline() -> None:
    context.configure(
        url=config.get_main_option("sqlalchemy.url") or resolve_url(None),
        target_metadata=target_metadata,
        version_table=VERSION_TABLE,
        literal_binds=True,
    )
    with context.begin_transaction():
        context.run_migrations()


def run_migrations_online() -> None:
    connection = config.attributes.get("connection")
    if connection is not None:
        configure(connection)
        with context.begin_transaction():
            context.run_migrations()
        return
    engine = make_engine(config.get_main_option("sqlalchemy.url") or resolve_url(None))
    with writer(engine).connect() as own_connection, own_connection.begin():
        configure(own_connection)
        context.run_migrations()


if context.is_offline_mode():
    run_migrations_offline()
else:
    run_migrations_online()
