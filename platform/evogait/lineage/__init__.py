"""The lineage database: every robot, controller, trial and generation of every run, in SQL.

The only package that imports SQLAlchemy. Only the coordinator writes (through
:class:`LineageStore`); workers never touch the database.
"""

from evogait.lineage.engine import DATABASE_URL_ENV, DEFAULT_DATABASE_URL
from evogait.lineage.errors import (
    DatabaseUnavailableError,
    DatabaseURLError,
    IntegrityViolationError,
    LineageError,
    QueryError,
    ReadOnlyViolationError,
    SchemaError,
    UnknownRunError,
)
from evogait.lineage.models import RunStatus
from evogait.lineage.records import (
    Ancestor,
    Checkpoint,
    GenerationRecord,
    GenerationStats,
    LearningTrial,
    RobotRecord,
    RunRecord,
)
from evogait.lineage.store import LineageStore, UnitOfWork

__all__ = [
    "DATABASE_URL_ENV",
    "DEFAULT_DATABASE_URL",
    "Ancestor",
    "Checkpoint",
    "DatabaseURLError",
    "DatabaseUnavailableError",
    "GenerationRecord",
    "GenerationStats",
    "IntegrityViolationError",
    "LearningTrial",
    "LineageError",
    "LineageStore",
    "QueryError",
    "ReadOnlyViolationError",
    "RobotRecord",
    "RunRecord",
    "RunStatus",
    "SchemaError",
    "UnitOfWork",
    "UnknownRunError",
]
