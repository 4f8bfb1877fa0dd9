"""The lineage database's user-facing errors: each message is one line with no password in it."""

from __future__ import annotations


class LineageError(Exception):
    """Base class: a problem the user can fix (bad URL, unreachable server, old schema…).

    The CLI prints ``str(error)`` as one line and exits with code 2; messages never contain a
    password (URLs are masked before they are formatted in).
    """


class DatabaseURLError(LineageError):
    """The database URL is malformed or names a backend evogait does not support."""


class DatabaseUnavailableError(LineageError):
    """The database cannot be reached or refuses the connection (host, port, credentials…)."""


class SchemaError(LineageError):
    """The database's schema is not the one this evogait expects (out of date, newer, foreign)."""


class UnknownRunError(LineageError):
    """A run id that is not in the database."""


class ReadOnlyViolationError(LineageError):
    """A statement sent through a read-only connection tried to write."""


class QueryError(LineageError):
    """A user's SQL statement failed (syntax error, unknown table…)."""


class IntegrityViolationError(LineageError):
    """A write that breaks a constraint: a parent robot not recorded yet, a duplicate rank…"""
