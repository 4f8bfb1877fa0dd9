"""Running the ``evogait`` command in-process."""

from __future__ import annotations

from typer.testing import CliRunner, Result

from evogait.cli.app import app


def invoke(*args: str, input: str | None = None) -> Result:
    return CliRunner().invoke(app, list(args), input=input)
