"""Export one run's rows of the public tables: one CSV or Parquet file per table.

Rows are streamed in batches, so a paper-scale run (200,000 learning trials) never sits in
memory at once. Floats keep full precision (``repr`` in CSV, float64 in Parquet); NaN and ±inf are
written as ``nan``/``inf``/``-inf`` in CSV and as IEEE values in Parquet; timestamps are UTC.
"""

from __future__ import annotations

import csv
from datetime import datetime
from pathlib import Path
from typing import Any, Final

import pyarrow as pa
import pyarrow.parquet as pq
from sqlalchemy import Boolean, Column, Float, Integer

from evogait.lineage.models import PUBLIC_TABLES
from evogait.lineage.queries import public_table, table_batches
from evogait.lineage.store import LineageStore
from evogait.lineage.types import PortableFloat, UTCDateTime

FORMATS: Final = ("csv", "parquet")


def _arrow_type(column: Column[Any]) -> Any:
    kind = column.type
    if isinstance(kind, PortableFloat | Float):
        return pa.float64()
    if isinstance(kind, UTCDateTime):
        return pa.timestamp("us", tz="UTC")
    if isinstance(kind, Boolean):
        return pa.bool_()
    if isinstance(kind, Integer):
        return pa.int64()
    return pa.string()


def arrow_schema(table_name: str) -> Any:
    """The Parquet schema of a public table, column for column."""
    table = public_table(table_name)
    return pa.schema(
        [pa.field(c.name, _arrow_type(c), nullable=bool(c.nullable)) for c in table.columns]
    )


def _csv_value(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, datetime):
        return value.isoformat()
    return value


def export_run(store: LineageStore, run_id: int, out_dir: Path, fmt: str) -> list[tuple[Path, int]]:
    """Write ``<table>.<fmt>`` for each public table into ``out_dir``; returns (path, rows).

    Raises :class:`~evogait.lineage.errors.UnknownRunError` for a run that does not exist.
    """
    if fmt not in FORMATS:
        raise ValueError(f"format: expected one of {', '.join(FORMATS)}, got {fmt!r}")
    store.get_run(run_id)
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[tuple[Path, int]] = []
    with store.engine.connect() as connection:
        for name in PUBLIC_TABLES:
            path = out_dir / f"{name}.{fmt}"
            count = 0
            if fmt == "csv":
                with path.open("w", newline="", encoding="utf-8") as handle:
                    writer = csv.writer(handle, lineterminator="\n")
                    writer.writerow([c.name for c in public_table(name).columns])
                    for _, rows in table_batches(connection, name, run_id):
                        writer.writerows([_csv_value(v) for v in row] for row in rows)
                        count += len(rows)
            else:
                schema = arrow_schema(name)
                with pq.ParquetWriter(path, schema) as parquet:
                    for columns, rows in table_batches(connection, name, run_id):
                        arrays = [
                            pa.array([row[i] for row in rows], type=schema.field(i).type)
                            for i in range(len(columns))
                        ]
                        parquet.write_table(pa.Table.from_arrays(arrays, schema=schema))
                        count += len(rows)
                    if count == 0:
                        parquet.write_table(schema.empty_table())
            written.append((path, count))
        connection.rollback()
    return written
