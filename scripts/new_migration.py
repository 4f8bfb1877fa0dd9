"""Autogenerate the next lineage migration from the models: ``new_migration.py REV_ID MESSAGE``.

Builds a scratch SQLite database at the current head, compares it with
``evogait.lineage.models`` and writes ``migrations/versions/<REV_ID>_<message>.py``. Read and
edit the result before committing it (autogenerate misses renames and server defaults), and run
the lineage tests: they fail while the models and the migrations differ.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "platform"))

from alembic import command

from evogait.lineage.engine import make_engine, writer
from evogait.lineage.migrate import alembic_config


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("rev_id", help="the new revision's id, e.g. 0002")
    parser.add_argument("message", help="what the migration changes")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as folder:
        engine = make_engine(f"sqlite:///{Path(folder) / 'scratch.db'}")
        with writer(engine).connect() as connection, connection.begin():
            config = alembic_config(connection)
            command.upgrade(config, "head")
            command.revision(config, message=args.message, autogenerate=True, rev_id=args.rev_id)
        engine.dispose()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
