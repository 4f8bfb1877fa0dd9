"""The store's record types: frozen dataclasses, so callers never hold SQLAlchemy objects.

Units: speeds and fitness in m/s, durations in seconds, timestamps timezone-aware UTC. JSON fields
(config, genotype, body, checkpoint state) are text the caller produced; weights are tuples of
floats, one per CPG weight in the brain's order.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime

from evogait.core.descriptors import Descriptors
from evogait.lineage.models import RunStatus


@dataclass(frozen=True, slots=True)
class RunRecord:
    """A run as stored, including its queue bookkeeping (lease, attempts)."""

    run_id: int
    name: str
    mode: str
    seed: int
    status: RunStatus
    config: str
    config_hash: str
    batch: str | None
    evogait_version: str
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    lease_owner: str | None
    lease_heartbeat_at: datetime | None
    lease_expires_at: datetime | None
    attempts: int
    error: str | None


@dataclass(frozen=True, slots=True)
class RobotRecord:
    """One robot's job result: identity, lineage, controller, speeds and descriptors.

    ``fitness`` is ``None`` for an invalid body (it ranks below every valid robot) and 0 for an
    unstable simulation; ``learned_speed``/``learned_weights`` are ``None`` without learning.
    """

    run_id: int
    robot_id: int
    born_generation: int
    slot: int
    parent1_id: int | None
    parent2_id: int | None
    genotype: str
    body: str
    valid: bool
    unstable: bool
    inherited_weights: tuple[float, ...]
    learned_weights: tuple[float, ...] | None
    inherited_speed: float | None
    learned_speed: float | None
    fitness: float | None
    descriptors: Descriptors
    job_seconds: float | None = None
    worker: str | None = None
    recorded_at: datetime | None = None

    @property
    def learning_delta(self) -> float | None:
        """Learned minus inherited speed (m/s): the morphological-intelligence measure."""
        if self.learned_speed is None or self.inherited_speed is None:
            return None
        return self.learned_speed - self.inherited_speed


@dataclass(frozen=True, slots=True)
class LearningTrial:
    """One controller evaluated while a robot learns.

    ``trial`` counts evaluations from 0; ``generation`` is the learner's generation (0 for its
    initial population); ``predicted_speed`` is the surrogate's estimate (``None`` in generation 0).
    """

    trial: int
    generation: int
    speed: float
    predicted_speed: float | None
    weights: tuple[float, ...]


@dataclass(frozen=True, slots=True)
class GenerationStats:
    """Fitness summary of a generation's survivors (m/s); None if there is nothing to average."""

    mean_fitness: float | None
    max_fitness: float | None
    mean_learning_delta: float | None


@dataclass(frozen=True, slots=True)
class GenerationRecord:
    run_id: int
    generation: int
    mean_fitness: float | None
    max_fitness: float | None
    mean_learning_delta: float | None
    finished_at: datetime


@dataclass(frozen=True, slots=True)
class Checkpoint:
    """The coordinator's opaque state after ``generation``, exactly as it handed it in."""

    run_id: int
    generation: int
    state: str
    created_at: datetime


@dataclass(frozen=True, slots=True)
class Ancestor:
    """A robot in an ancestry: the queried robot and every robot it descends from."""

    robot_id: int
    born_generation: int
    parent1_id: int | None
    parent2_id: int | None
    valid: bool
    fitness: float | None
    inherited_speed: float | None
    learned_speed: float | None
