"""The ``evogait`` command: the only place that picks concrete adapters."""

from __future__ import annotations

import typer

from evogait.cli import bench as bench_cli
from evogait.cli import db as db_cli
from evogait.cli import evaluate as evaluate_cli
from evogait.cli import genome
from evogait.cli import learn as learn_cli
from evogait.cli import queue as queue_cli
from evogait.cli import run as run_cli

app = typer.Typer(
    name="evogait",
    help="Evolve modular robots grown from L-system grammars, with lifetime gait learning.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)
app.add_typer(genome.app, name="genome")
app.command("evaluate")(evaluate_cli.evaluate_command)
app.command("bench")(bench_cli.bench_command)
app.command("learn")(learn_cli.learn_command)
app.command("run")(run_cli.run_command)
app.command("resume")(run_cli.resume_command)
app.command("status")(run_cli.status_command)
app.command("submit")(queue_cli.submit_command)
app.command("work")(queue_cli.work_command)
app.command("cancel")(queue_cli.cancel_command)

app.add_typer(db_cli.app, name="db")
app.command("sql")(db_cli.sql_command)
app.command("export")(db_cli.export_command)
app.command("lineage")(db_cli.lineage_command)


def main() -> None:
    app()
