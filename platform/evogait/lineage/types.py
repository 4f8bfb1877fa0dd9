"""Column types that behave the same on SQLite and PostgreSQL."""

from __future__ import annotations

import math
from collections.abc import Callable
from datetime import UTC, datetime
from typing import Any, Final

from sqlalchemy import DateTime, Double
from sqlalchemy.engine import Dialect
from sqlalchemy.types import TypeDecorator

#: SQLite turns a NaN REAL into NULL, so a NaN is stored there as this text (REAL affinity keeps a
#: string that is not a number as TEXT); PostgreSQL's double precision holds NaN natively.
SQLITE_NAN_TEXT: Final = "NaN"


class PortableFloat(TypeDecorator[float]):
    """A double-precision float whose NaN and ±inf round-trip on both backends; NULL stays NULL."""

    impl = Double
    cache_ok = True

    def process_bind_param(self, value: float | None, dialect: Dialect) -> Any:
        if value is None:
            return None
        number = float(value)
        if dialect.name == "sqlite" and math.isnan(number):
            return SQLITE_NAN_TEXT
        return number

    def bind_processor(self, dialect: Dialect) -> Callable[[Any], Any]:
        # The default would pass our "NaN" text on to Double's own processor, which turns it
        # back into a float (and SQLite then into NULL); ours is the whole conversion.
        def process(value: Any) -> Any:
            return self.process_bind_param(value, dialect)

        return process

    def process_result_value(self, value: Any, dialect: Dialect) -> float | None:
        if value is None:
            return None
        if isinstance(value, str):
            # Only our NaN marker is ever stored as text; float() also accepts "inf" spellings.
            return float(value)
        return float(value)


class UTCDateTime(TypeDecorator[datetime]):
    """A timestamp stored in UTC and always read back timezone-aware (UTC).

    SQLite keeps timestamps as ISO text without an offset, so values are converted to UTC before
    they are written; that also makes string comparison of two timestamps chronological there.
    """

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect: Dialect) -> Any:
        if value is None:
            return None
        if value.tzinfo is None:
            raise ValueError(f"timestamp {value.isoformat()} has no timezone; pass UTC")
        utc = value.astimezone(UTC)
        return utc.replace(tzinfo=None) if dialect.name == "sqlite" else utc

    def process_result_value(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        if value is None:
            return None
        if value.tzinfo is None:
            return value.replace(tzinfo=UTC)
        return value.astimezone(UTC)
