"""The lineage schema as typed SQLAlchemy 2 models (the migrations must match them exactly).

Table and column names are the public SQL interface documented in ``docs/lineage.md``: each table
lists its public columns first, in the documented order, then the bookkeeping columns the
coordinator and the run queue need. Speeds are m/s, durations seconds, timestamps UTC.
"""

from __future__ import annotations

from datetime import datetime
from enum import StrEnum
from typing import Final

from sqlalchemy import (
    BigInteger,
    Boolean,
    CheckConstraint,
    ForeignKey,
    ForeignKeyConstraint,
    Index,
    Integer,
    MetaData,
    String,
    Table,
    Text,
    UniqueConstraint,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column

from evogait.lineage.types import PortableFloat, UTCDateTime

#: Deterministic constraint names, so that later migrations can name what they alter or drop
#: (SQLite's batch mode and PostgreSQL both need the name).
NAMING_CONVENTION: Final = {
    "ix": "ix_%(table_name)s_%(column_0_N_name)s",
    "uq": "uq_%(table_name)s_%(column_0_N_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_N_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}


class RunStatus(StrEnum):
    """A run's place in its life: queued by ``submit``, worked by a coordinator, then terminal."""

    QUEUED = "queued"
    RUNNING = "running"
    FINISHED = "finished"
    FAILED = "failed"
    CANCELLED = "cancelled"

    @property
    def is_terminal(self) -> bool:
        return self in (RunStatus.FINISHED, RunStatus.FAILED, RunStatus.CANCELLED)


class Base(DeclarativeBase):
    metadata = MetaData(naming_convention=NAMING_CONVENTION)


class RunRow(Base):
    """One evolutionary run; also a row of the run queue (status and lease)."""

    __tablename__ = "runs"
    __table_args__ = (
        CheckConstraint(
            "status IN ('queued', 'running', 'finished', 'failed', 'cancelled')", name="status"
        ),
        CheckConstraint("attempts >= 0", name="attempts"),
        # The queue's claim query: queued runs, and running runs whose lease has expired.
        Index(None, "status", "lease_expires_at"),
        {"sqlite_autoincrement": True},  # never reuse the id of a deleted run
    )

    run_id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    name: Mapped[str] = mapped_column(String(200))
    mode: Mapped[str] = mapped_column(String(32))
    seed: Mapped[int] = mapped_column(BigInteger)
    status: Mapped[str] = mapped_column(String(16))
    config: Mapped[str] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime)
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    # Bookkeeping beyond the public columns.
    batch: Mapped[str | None] = mapped_column(String(200), index=True)
    config_hash: Mapped[str] = mapped_column(String(64))
    evogait_version: Mapped[str] = mapped_column(String(40))
    started_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    lease_owner: Mapped[str | None] = mapped_column(String(200))
    lease_heartbeat_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    lease_expires_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    attempts: Mapped[int] = mapped_column(Integer, server_default="0")
    error: Mapped[str | None] = mapped_column(Text)


class RobotRow(Base):
    """Every robot ever created in a run, with its controller, speeds and descriptors."""

    __tablename__ = "robots"
    __table_args__ = (
        ForeignKeyConstraint(
            ["run_id", "parent1_id"], ["robots.run_id", "robots.robot_id"], name="fk_robots_parent1"
        ),
        ForeignKeyConstraint(
            ["run_id", "parent2_id"], ["robots.run_id", "robots.robot_id"], name="fk_robots_parent2"
        ),
        UniqueConstraint("run_id", "born_generation", "slot"),
        CheckConstraint("robot_id >= 0", name="robot_id"),
    )

    run_id: Mapped[int] = mapped_column(
        ForeignKey("runs.run_id", ondelete="CASCADE"), primary_key=True
    )
    robot_id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=False)
    born_generation: Mapped[int] = mapped_column(Integer)
    slot: Mapped[int] = mapped_column(Integer)
    parent1_id: Mapped[int | None] = mapped_column(Integer)
    parent2_id: Mapped[int | None] = mapped_column(Integer)
    genotype: Mapped[str] = mapped_column(Text)
    valid: Mapped[bool] = mapped_column(Boolean)
    inherited_speed: Mapped[float | None] = mapped_column(PortableFloat)
    learned_speed: Mapped[float | None] = mapped_column(PortableFloat)
    learning_delta: Mapped[float | None] = mapped_column(PortableFloat)
    fitness: Mapped[float | None] = mapped_column(PortableFloat)
    absolute_size: Mapped[int] = mapped_column(Integer)
    bricks: Mapped[int] = mapped_column(Integer)
    hinges: Mapped[int] = mapped_column(Integer)
    width: Mapped[int] = mapped_column(Integer)
    height: Mapped[int] = mapped_column(Integer)
    proportion: Mapped[float] = mapped_column(PortableFloat)
    limbs: Mapped[float] = mapped_column(PortableFloat)
    coverage: Mapped[float] = mapped_column(PortableFloat)
    branching: Mapped[float] = mapped_column(PortableFloat)
    length_of_limbs: Mapped[float] = mapped_column(PortableFloat)
    symmetry: Mapped[float] = mapped_column(PortableFloat)
    # Bookkeeping beyond the public columns.
    unstable: Mapped[bool] = mapped_column(Boolean)
    body: Mapped[str] = mapped_column(Text)
    inherited_weights: Mapped[str] = mapped_column(Text)
    learned_weights: Mapped[str | None] = mapped_column(Text)
    job_seconds: Mapped[float | None] = mapped_column(PortableFloat)
    worker: Mapped[str | None] = mapped_column(String(200))
    recorded_at: Mapped[datetime] = mapped_column(UTCDateTime)


class GenerationRow(Base):
    """Statistics of a run's generation once its survivors are chosen (generation 0: initial)."""

    __tablename__ = "generations"

    run_id: Mapped[int] = mapped_column(
        ForeignKey("runs.run_id", ondelete="CASCADE"), primary_key=True
    )
    generation: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=False)
    mean_fitness: Mapped[float | None] = mapped_column(PortableFloat)
    max_fitness: Mapped[float | None] = mapped_column(PortableFloat)
    mean_learning_delta: Mapped[float | None] = mapped_column(PortableFloat)
    finished_at: Mapped[datetime] = mapped_column(UTCDateTime)


class PopulationRow(Base):
    """Membership of the population after each generation's survivor selection."""

    __tablename__ = "population"
    __table_args__ = (
        ForeignKeyConstraint(
            ["run_id", "generation"],
            ["generations.run_id", "generations.generation"],
            ondelete="CASCADE",
        ),
        ForeignKeyConstraint(
            ["run_id", "robot_id"], ["robots.run_id", "robots.robot_id"], ondelete="CASCADE"
        ),
        UniqueConstraint("run_id", "generation", "rank"),
    )

    run_id: Mapped[int] = mapped_column(Integer, primary_key=True)
    generation: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=False)
    robot_id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=False)
    rank: Mapped[int] = mapped_column(Integer)


class TrialRow(Base):
    """One controller evaluated during a robot's learning (RevDEknn), in evaluation order."""

    __tablename__ = "learning_trials"
    __table_args__ = (
        ForeignKeyConstraint(
            ["run_id", "robot_id"], ["robots.run_id", "robots.robot_id"], ondelete="CASCADE"
        ),
    )

    run_id: Mapped[int] = mapped_column(Integer, primary_key=True)
    robot_id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=False)
    trial: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=False)
    generation: Mapped[int] = mapped_column(Integer)
    speed: Mapped[float] = mapped_column(PortableFloat)
    predicted_speed: Mapped[float | None] = mapped_column(PortableFloat)
    weights: Mapped[str] = mapped_column(Text)


class CheckpointRow(Base):
    """The coordinator's opaque state (EA and RNG) after a generation, to resume from."""

    __tablename__ = "checkpoints"
    __table_args__ = (
        ForeignKeyConstraint(
            ["run_id", "generation"],
            ["generations.run_id", "generations.generation"],
            ondelete="CASCADE",
        ),
    )

    run_id: Mapped[int] = mapped_column(Integer, primary_key=True)
    generation: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=False)
    state: Mapped[str] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime)


#: The public tables in the order ``export`` writes them.
PUBLIC_TABLES: Final = ("runs", "robots", "population", "learning_trials", "generations")
#: The views of the public interface (created by the migrations, not part of the models).
PUBLIC_VIEWS: Final = ("survivors",)


def table_of(model: type[Base]) -> Table:
    """The Core table of a model, typed as a ``Table`` (for inserts and updates)."""
    table = model.__table__
    assert isinstance(table, Table)
    return table
