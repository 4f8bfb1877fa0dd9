"""One-line user errors for every command: a message naming the field or file, exit code 2."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import NoReturn

import typer

from evogait.lineage.errors import LineageError

USER_ERROR_EXIT: int = 2


class UserError(Exception):
    """A mistake in what the user gave us; its message is shown as is, without a traceback."""


def fail(message: str) -> NoReturn:
    """Print ``error: message`` on stderr and exit with code 2."""
    print(f"error: {message}", file=sys.stderr)
    raise typer.Exit(USER_ERROR_EXIT)


@contextmanager
def reported(source: str | None = None) -> Iterator[None]:
    """Turn the user errors raised inside the block into one line naming ``source``.

    ``ValueError`` is what the pure core raises for malformed input (it subclasses it for its
    own error types), so it is a user error here, not a crash.
    """
    try:
        yield
    except LineageError as error:
        fail(str(error))  # already one line, password masked, naming what is wrong
    except (UserError, ValueError) as error:
        fail(f"{source}: {error}" if source else str(error))
    except OSError as error:
        fail(f"{error.filename or source}: {error.strerror or error}")
