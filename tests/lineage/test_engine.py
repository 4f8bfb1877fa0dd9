"""Database URLs: defaults, normalisation, masking (no backend needed)."""

from __future__ import annotations

import pytest
from sqlalchemy import exc

from evogait.lineage.engine import (
    DEFAULT_DATABASE_URL,
    connection_errors,
    mask_text,
    masked,
    parse_url,
    resolve_url,
)
from evogait.lineage.errors import DatabaseUnavailableError, DatabaseURLError


def test_url_resolution_order() -> None:
    assert resolve_url(None, {}) == DEFAULT_DATABASE_URL == "sqlite:///evogait.db"
    assert resolve_url(None, {"EVOGAIT_DATABASE_URL": "sqlite:///env.db"}) == "sqlite:///env.db"
    assert resolve_url("sqlite:///flag.db", {"EVOGAIT_DATABASE_URL": "x"}) == "sqlite:///flag.db"


def test_postgres_urls_mean_psycopg_3() -> None:
    for text in ("postgresql://u:p@h/db", "postgres://u:p@h/db", "postgresql+psycopg://u:p@h/db"):
        assert parse_url(text).drivername == "postgresql+psycopg"
    with pytest.raises(DatabaseURLError, match="psycopg 3"):
        parse_url("postgresql+psycopg2://u:secret@h/db")


def test_masking_parsed_and_unparsable_urls() -> None:
    assert masked(parse_url("postgresql://alice:hunter22@db:5432/lab")) == (
        "postgresql+psycopg://alice:***@db:5432/lab"
    )
    assert (
        mask_text("postgresql://alice:hunter22@db:port/lab") == "postgresql://alice:***@db:port/lab"
    )
    with pytest.raises(DatabaseURLError) as refused:
        parse_url("postgresql://alice:hunter22@db:port/lab")
    assert "hunter22" not in str(refused.value) and "alice:***@" in str(refused.value)


def test_driver_messages_are_scrubbed_of_the_password() -> None:
    url = parse_url("postgresql://alice:x@db/lab")
    error = exc.OperationalError("connect", {}, Exception('password "x" rejected\nexit now'))
    with pytest.raises(DatabaseUnavailableError) as caught, connection_errors(url):
        raise error
    message = str(caught.value)
    assert message == (
        'cannot use database postgresql+psycopg://alice:***@db/lab: password "***" rejected; '
        "exit now"
    )
