"""Initial lineage schema: runs, robots, population, learning trials, generations, checkpoints.

Also the ``survivors`` view (population joined with the robots' speeds and descriptors).

Revision ID: 0001
Revises:
Create Date: 2026-12-13 18:42:56.158977
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

# A frozen copy: a migration must not change when the application's queries do.
SURVIVORS_VIEW = """
CREATE VIEW survivors AS
SELECT p.run_id, p.generation, p.rank, r.robot_id, r.born_generation, r.parent1_id,
       r.parent2_id, r.valid, r.inherited_speed, r.learned_speed, r.learning_delta, r.fitness,
       r.absolute_size, r.bricks, r.hinges, r.width, r.height, r.proportion, r.limbs,
       r.coverage, r.branching, r.length_of_limbs, r.symmetry
FROM population AS p
JOIN robots AS r ON r.run_id = p.run_id AND r.robot_id = p.robot_id
"""

revision: str = "0001"
down_revision: str | None = None
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "runs",
        sa.Column("run_id", sa.Integer(), autoincrement=True, nullable=False),
        sa.Column("name", sa.String(length=200), nullable=False),
        sa.Column("mode", sa.String(length=32), nullable=False),
        sa.Column("seed", sa.BigInteger(), nullable=False),
        sa.Column("status", sa.String(length=16), nullable=False),
        sa.Column("config", sa.Text(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("finished_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("batch", sa.String(length=200), nullable=True),
        sa.Column("config_hash", sa.String(length=64), nullable=False),
        sa.Column("evogait_version", sa.String(length=40), nullable=False),
        sa.Column("started_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("lease_owner", sa.String(length=200), nullable=True),
        sa.Column("lease_heartbeat_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("lease_expires_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("attempts", sa.Integer(), server_default="0", nullable=False),
        sa.Column("error", sa.Text(), nullable=True),
        sa.CheckConstraint(
            "status IN ('queued', 'running', 'finished', 'failed', 'cancelled')",
            name=op.f("ck_runs_status"),
        ),
        sa.CheckConstraint("attempts >= 0", name=op.f("ck_runs_attempts")),
        sa.PrimaryKeyConstraint("run_id", name=op.f("pk_runs")),
        sqlite_autoincrement=True,
    )
    with op.batch_alter_table("runs", schema=None) as batch_op:
        batch_op.create_index(batch_op.f("ix_runs_batch"), ["batch"], unique=False)
        batch_op.create_index(
            batch_op.f("ix_runs_status_lease_expires_at"),
            ["status", "lease_expires_at"],
            unique=False,
        )

    op.create_table(
        "generations",
        sa.Column("run_id", sa.Integer(), nullable=False),
        sa.Column("generation", sa.Integer(), autoincrement=False, nullable=False),
        sa.Column("mean_fitness", sa.Double(), nullable=True),
        sa.Column("max_fitness", sa.Double(), nullable=True),
        sa.Column("mean_learning_delta", sa.Double(), nullable=True),
        sa.Column("finished_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(
            ["run_id"], ["runs.run_id"], name=op.f("fk_generations_run_id_runs"), ondelete="CASCADE"
        ),
        sa.PrimaryKeyConstraint("run_id", "generation", name=op.f("pk_generations")),
    )
    op.create_table(
        "robots",
        sa.Column("run_id", sa.Integer(), nullable=False),
        sa.Column("robot_id", sa.Integer(), autoincrement=False, nullable=False),
        sa.Column("born_generation", sa.Integer(), nullable=False),
        sa.Column("slot", sa.Integer(), nullable=False),
        sa.Column("parent1_id", sa.Integer(), nullable=True),
        sa.Column("parent2_id", sa.Integer(), nullable=True),
        sa.Column("genotype", sa.Text(), nullable=False),
        sa.Column("valid", sa.Boolean(), nullable=False),
        sa.Column("inherited_speed", sa.Double(), nullable=True),
        sa.Column("learned_speed", sa.Double(), nullable=True),
        sa.Column("learning_delta", sa.Double(), nullable=True),
        sa.Column("fitness", sa.Double(), nullable=True),
        sa.Column("absolute_size", sa.Integer(), nullable=False),
        sa.Column("bricks", sa.Integer(), nullable=False),
        sa.Column("hinges", sa.Integer(), nullable=False),
        sa.Column("width", sa.Integer(), nullable=False),
        sa.Column("height", sa.Integer(), nullable=False),
        sa.Column("proportion", sa.Double(), nullable=False),
        sa.Column("limbs", sa.Double(), nullable=False),
        sa.Column("coverage", sa.Double(), nullable=False),
        sa.Column("branching", sa.Double(), nullable=False),
        sa.Column("length_of_limbs", sa.Double(), nullable=False),
        sa.Column("symmetry", sa.Double(), nullable=False),
        sa.Column("unstable", sa.Boolean(), nullable=False),
        sa.Column("body", sa.Text(), nullable=False),
        sa.Column("inherited_weights", sa.Text(), nullable=False),
        sa.Column("learned_weights", sa.Text(), nullable=True),
        sa.Column("job_seconds", sa.Double(), nullable=True),
        sa.Column("worker", sa.String(length=200), nullable=True),
        sa.Column("recorded_at", sa.DateTime(timezone=True), nullable=False),
        sa.CheckConstraint("robot_id >= 0", name=op.f("ck_robots_robot_id")),
        sa.ForeignKeyConstraint(
            ["run_id", "parent1_id"], ["robots.run_id", "robots.robot_id"], name="fk_robots_parent1"
        ),
        sa.ForeignKeyConstraint(
            ["run_id", "parent2_id"], ["robots.run_id", "robots.robot_id"], name="fk_robots_parent2"
        ),
        sa.ForeignKeyConstraint(
            ["run_id"], ["runs.run_id"], name=op.f("fk_robots_run_id_runs"), ondelete="CASCADE"
        ),
        sa.PrimaryKeyConstraint("run_id", "robot_id", name=op.f("pk_robots")),
        sa.UniqueConstraint(
            "run_id", "born_generation", "slot", name=op.f("uq_robots_run_id_born_generation_slot")
        ),
    )
    op.create_table(
        "checkpoints",
        sa.Column("run_id", sa.Integer(), nullable=False),
        sa.Column("generation", sa.Integer(), autoincrement=False, nullable=False),
        sa.Column("state", sa.Text(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(
            ["run_id", "generation"],
            ["generations.run_id", "generations.generation"],
            name=op.f("fk_checkpoints_run_id_generation_generations"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("run_id", "generation", name=op.f("pk_checkpoints")),
    )
    op.create_table(
        "learning_trials",
        sa.Column("run_id", sa.Integer(), nullable=False),
        sa.Column("robot_id", sa.Integer(), autoincrement=False, nullable=False),
        sa.Column("trial", sa.Integer(), autoincrement=False, nullable=False),
        sa.Column("generation", sa.Integer(), nullable=False),
        sa.Column("speed", sa.Double(), nullable=False),
        sa.Column("predicted_speed", sa.Double(), nullable=True),
        sa.Column("weights", sa.Text(), nullable=False),
        sa.ForeignKeyConstraint(
            ["run_id", "robot_id"],
            ["robots.run_id", "robots.robot_id"],
            name=op.f("fk_learning_trials_run_id_robot_id_robots"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("run_id", "robot_id", "trial", name=op.f("pk_learning_trials")),
    )
    op.create_table(
        "population",
        sa.Column("run_id", sa.Integer(), nullable=False),
        sa.Column("generation", sa.Integer(), autoincrement=False, nullable=False),
        sa.Column("robot_id", sa.Integer(), autoincrement=False, nullable=False),
        sa.Column("rank", sa.Integer(), nullable=False),
        sa.ForeignKeyConstraint(
            ["run_id", "generation"],
            ["generations.run_id", "generations.generation"],
            name=op.f("fk_population_run_id_generation_generations"),
            ondelete="CASCADE",
        ),
        sa.ForeignKeyConstraint(
            ["run_id", "robot_id"],
            ["robots.run_id", "robots.robot_id"],
            name=op.f("fk_population_run_id_robot_id_robots"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("run_id", "generation", "robot_id", name=op.f("pk_population")),
        sa.UniqueConstraint(
            "run_id", "generation", "rank", name=op.f("uq_population_run_id_generation_rank")
        ),
    )
    op.execute(SURVIVORS_VIEW)


def downgrade() -> None:
    op.execute("DROP VIEW survivors")
    op.drop_table("population")
    op.drop_table("learning_trials")
    op.drop_table("checkpoints")
    op.drop_table("robots")
    op.drop_table("generations")
    with op.batch_alter_table("runs", schema=None) as batch_op:
        batch_op.drop_index(batch_op.f("ix_runs_status_lease_expires_at"))
        batch_op.drop_index(batch_op.f("ix_runs_batch"))

    op.drop_table("runs")
