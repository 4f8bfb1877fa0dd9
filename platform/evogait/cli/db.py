"""``evogait db …``, ``sql``, ``export`` and ``lineage``: the lineage database from the shell.

Every command takes ``--db URL`` (default ``$EVOGAIT_DATABASE_URL``, else ``sqlite:///evogait.db``).
Reading commands open the database read-only; a database problem is one line on stderr with the
password masked, and exit code 2.
"""

from __future__ import annotations

import csv
import json
import math
import sys
from datetime import datetime
from decimal import Decimal
from enum import StrEnum
from pathlib import Path
from typing import IO, Annotated, Any

import typer
from rich.console import Console
from rich.table import Table as RichTable
from rich.tree import Tree

from evogait.cli.errors import fail, reported
from evogait.lineage import DATABASE_URL_ENV, Ancestor, LineageStore
from evogait.lineage.engine import (
    connection_errors,
    make_engine,
    masked,
    parse_url,
    resolve_url,
)
from evogait.lineage.export import export_run
from evogait.lineage.migrate import UPGRADE_FIX, head_revision, schema_state, upgrade
from evogait.lineage.queries import QueryStream, stream_read_only

app = typer.Typer(
    help="Create, upgrade and inspect the lineage database's schema.", no_args_is_help=True
)

#: The shared ``--db`` option of every command that opens the lineage database.
DatabaseOption = Annotated[
    str | None,
    typer.Option(
        "--db",
        envvar=DATABASE_URL_ENV,
        help="Database URL: sqlite:///FILE or postgresql+psycopg://USER:PASSWORD@HOST/DB "
        "(default: sqlite:///evogait.db in the working directory).",
        show_default=False,
        show_envvar=True,
    ),
]


class OutputFormat(StrEnum):
    TABLE = "table"
    CSV = "csv"
    JSON = "json"


class ExportFormat(StrEnum):
    CSV = "csv"
    PARQUET = "parquet"


@app.command("upgrade")
def upgrade_command(db: DatabaseOption = None) -> None:
    """Create the schema in a new database, or migrate an older one to this evogait's head."""
    with reported():
        url = parse_url(resolve_url(db))
        engine = make_engine(url)
        try:
            before, after = upgrade(engine)
        finally:
            engine.dispose()
    if before == after:
        typer.echo(f"{masked(url)}: already at schema revision {after} (head)")
    else:
        typer.echo(f"{masked(url)}: upgraded from {before or 'an empty database'} to {after}")


@app.command("current")
def current_command(db: DatabaseOption = None) -> None:
    """Show the database's schema revision and whether it is this evogait's head."""
    with reported():
        url = parse_url(resolve_url(db))
        head = head_revision()
        engine = make_engine(url, read_only=True)
        try:
            with connection_errors(url), engine.connect() as connection:
                state = schema_state(connection)
        finally:
            engine.dispose()
    where = masked(url)
    if state.revision == head:
        typer.echo(f"{where}: schema revision {head} (head)")
    elif state.revision is None:
        typer.echo(f"{where}: no evogait schema (head is {head}): {UPGRADE_FIX}")
    else:
        typer.echo(f"{where}: schema revision {state.revision}, head is {head}: {UPGRADE_FIX}")


def _json_value(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        # JSON has no NaN or infinity; spell them as strings rather than emit invalid JSON.
        return "NaN" if math.isnan(value) else ("Infinity" if value > 0 else "-Infinity")
    if isinstance(value, Decimal):
        return _json_value(float(value))
    if isinstance(value, datetime):
        return value.isoformat()
    if isinstance(value, bytes | memoryview):
        return bytes(value).hex()
    return value


def _text_value(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, datetime):
        return value.isoformat()
    if isinstance(value, bytes | memoryview):
        return bytes(value).hex()
    return str(value)


def write_rows(stream: QueryStream, fmt: OutputFormat, out: IO[str]) -> None:
    """Print a statement's rows; CSV and JSON are written batch by batch as they are fetched."""
    if fmt is OutputFormat.CSV:
        writer = csv.writer(out, lineterminator="\n")
        writer.writerow(stream.columns)
        for batch in stream.batches:
            writer.writerows([_text_value(v) for v in row] for row in batch)
    elif fmt is OutputFormat.JSON:
        out.write("[")
        separator = ""
        for batch in stream.batches:
            for row in batch:
                record = dict(zip(stream.columns, map(_json_value, row), strict=True))
                out.write(separator + json.dumps(record))
                separator = ", "
        out.write("]\n")
    else:
        # A table is laid out once every row is known.
        table = RichTable(*stream.columns, show_lines=False)
        for batch in stream.batches:
            for row in batch:
                table.add_row(*("NULL" if v is None else _text_value(v) for v in row))
        Console(file=out).print(table)


def sql_command(
    query: Annotated[str, typer.Argument(help="One SQL statement (it may only read).")],
    fmt: Annotated[
        OutputFormat, typer.Option("--format", help="table, csv or json.")
    ] = OutputFormat.TABLE,
    db: DatabaseOption = None,
) -> None:
    """Run one read-only SQL statement over the lineage and print its rows."""
    with reported():
        engine = make_engine(parse_url(resolve_url(db)), read_only=True)
        try:
            with stream_read_only(engine, query) as stream:
                write_rows(stream, fmt, sys.stdout)
        finally:
            engine.dispose()


def export_command(
    run: Annotated[int, typer.Option("--run", help="The run to export.")],
    out: Annotated[Path, typer.Option("--out", help="Folder for the files (created).")],
    fmt: Annotated[
        ExportFormat, typer.Option("--format", help="csv or parquet.")
    ] = ExportFormat.CSV,
    db: DatabaseOption = None,
) -> None:
    """Write one file per public table (runs, robots, population, learning_trials,
    generations) with the rows of one run."""
    with reported(), LineageStore.open(db, read_only=True) as store:
        try:
            written = export_run(store, run, out, fmt.value)
        except OSError as error:
            fail(f"{error.filename or out}: {error.strerror or error}")
    for path, rows in written:
        typer.echo(f"{path}: {rows} rows")


def _speed_text(value: float | None) -> str:
    # Stored in m/s, shown in cm/s as in the paper.
    return "no fitness" if value is None else f"{value * 100:.2f} cm/s"


def _label(ancestor: Ancestor) -> str:
    label = (
        f"robot {ancestor.robot_id} · generation {ancestor.born_generation} · "
        f"fitness {_speed_text(ancestor.fitness)}"
    )
    return label if ancestor.valid else f"{label} · invalid body"


def ancestry_tree(run_id: int, ancestors: list[Ancestor]) -> Tree:
    """The ancestry as a tree, root first; a robot reached again is shown once, then referenced."""
    by_id = {a.robot_id: a for a in ancestors}
    shown: set[int] = set()
    root = ancestors[0]
    tree = Tree(f"run {run_id} · {_label(root)}")

    def grow(node: Tree, robot: Ancestor) -> None:
        shown.add(robot.robot_id)
        for parent_id in (robot.parent1_id, robot.parent2_id):
            if parent_id is None or parent_id not in by_id:
                continue
            if parent_id in shown:
                node.add(f"robot {parent_id} (shown above)")
                continue
            grow(node.add(_label(by_id[parent_id])), by_id[parent_id])

    grow(tree, root)
    return tree


def lineage_command(
    robot_id: Annotated[int, typer.Argument(help="The robot whose ancestry to show.")],
    run: Annotated[
        int | None,
        typer.Option("--run", help="Its run (needed when several runs have this robot id)."),
    ] = None,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print the ancestors as JSON instead of a tree.")
    ] = False,
    db: DatabaseOption = None,
) -> None:
    """Show a robot's ancestry: both parents of every robot back to the initial population."""
    with reported(), LineageStore.open(db, read_only=True) as store:
        if run is None:
            runs = store.runs_with_robot(robot_id)
            if not runs:
                fail(f"robot {robot_id}: no run has such a robot")
            if len(runs) > 1:
                listed = ", ".join(map(str, runs))
                fail(f"robot {robot_id} exists in runs {listed}: pick one with --run")
            run = runs[0]
        else:
            store.get_run(run)  # an unknown run is its own error
        ancestors = store.ancestry(run, robot_id)
    if not ancestors:
        fail(f"run {run} has no robot {robot_id}")
    if as_json:
        document = {
            "run_id": run,
            "robot_id": robot_id,
            # A robot's ancestry is a graph (ancestors are shared), so it is a list of nodes
            # with their parents' ids; speeds in m/s.
            "ancestors": [
                {
                    "robot_id": a.robot_id,
                    "born_generation": a.born_generation,
                    "parent1_id": a.parent1_id,
                    "parent2_id": a.parent2_id,
                    "valid": a.valid,
                    "fitness": _json_value(a.fitness),
                    "inherited_speed": _json_value(a.inherited_speed),
                    "learned_speed": _json_value(a.learned_speed),
                }
                for a in ancestors
            ],
        }
        typer.echo(json.dumps(document))
        return
    Console(file=sys.stdout).print(ancestry_tree(run, ancestors))
