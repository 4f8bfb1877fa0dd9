"""The job/result contract between the coordinator and the workers (SPEC §5, §8).

A job is self-contained: the genotype (its JSON form), the brain to start from, the simulation
settings, the learner's parameters and the seed. A worker needs nothing else, and returns a result
that the coordinator stores; both are pydantic models that survive a JSON round trip exactly
(``Model.model_validate_json(m.model_dump_json()) == m``), so they can cross any process or
machine boundary (Ray, a queue, a file).

Two modes share the contract: :class:`LearningJob` (Evolution + Learning: RevDEknn from the
inherited brain) and :class:`EvaluationJob` (Evolution Only: one evaluation of the inherited
brain). Speeds are in m/s; weights are the flat brain of length 3·n (n hinges, per hinge
``(w_xy, w_yx, w_xo)`` in decode order); times are in seconds.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Final

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    NonNegativeInt,
    field_validator,
    model_validator,
)

from evogait.core.body import DEFAULT_MAX_MODULES, Body, develop
from evogait.core.genome import Genotype, genotype_from_dict
from evogait.core.revdeknn import (
    DEFAULT_CROSSOVER_RATE,
    DEFAULT_GENERATIONS,
    DEFAULT_INIT_NOISE,
    DEFAULT_NEIGHBOURS,
    DEFAULT_POPULATION_SIZE,
    DEFAULT_SCALING_FACTOR,
    MIN_POPULATION_SIZE,
    RevDEParams,
    Selection,
)
from evogait.simulation import SimulationSettings

_FROZEN: Final = ConfigDict(extra="forbid", frozen=True)

Weight = Annotated[float, Field(ge=-1.0, le=1.0, allow_inf_nan=False)]
Seed = NonNegativeInt | Annotated[list[NonNegativeInt], Field(min_length=1)]
"""An integer, or the entropy of a ``numpy.random.SeedSequence`` such as ``[run_seed, generation,
slot]``: the coordinator derives one per robot (SPEC §8)."""


class LearnerConfig(BaseModel):
    """RevDEknn's parameters (SPEC §5); the defaults are the paper's (Table I).

    Attributes:
        population_size: N, the population and the evaluations per generation (≥ 4).
        scaling_factor: F of the reversible transform (> 0).
        crossover_rate: CR, the probability of keeping a transformed coordinate ([0, 1]).
        neighbours: K of the K-nearest-neighbour surrogate (≥ 1).
        generations: G, the initial population included (≥ 1); budget N + (G − 1)·N.
        init_noise: standard deviation of the noise around the inherited brain (≥ 0).
        selection: ``knn`` (RevDEknn), or the surrogate-free ``random``/``all`` variants used to
            measure what the surrogate brings (see docs/learning.md).
    """

    model_config = _FROZEN

    population_size: int = Field(default=DEFAULT_POPULATION_SIZE, ge=MIN_POPULATION_SIZE)
    scaling_factor: float = Field(default=DEFAULT_SCALING_FACTOR, gt=0.0, allow_inf_nan=False)
    crossover_rate: float = Field(default=DEFAULT_CROSSOVER_RATE, ge=0.0, le=1.0)
    neighbours: int = Field(default=DEFAULT_NEIGHBOURS, ge=1)
    generations: int = Field(default=DEFAULT_GENERATIONS, ge=1)
    init_noise: float = Field(default=DEFAULT_INIT_NOISE, ge=0.0, allow_inf_nan=False)
    selection: Selection = "knn"

    def to_params(self) -> RevDEParams:
        return RevDEParams(**self.model_dump())

    @property
    def budget(self) -> int:
        """Evaluations of one learning run (250 with the defaults)."""
        return self.to_params().budget


class _RobotJob(BaseModel):
    """What both modes share: which robot, under which physics."""

    model_config = _FROZEN

    job_id: str | None = Field(
        default=None, description="Opaque key echoed in the result, e.g. the robot's id."
    )
    genotype: dict[str, Any] = Field(description="The genotype's JSON form (SPEC §2).")
    max_modules: int = Field(default=DEFAULT_MAX_MODULES, ge=1)
    inherited_weights: list[Weight] | None = Field(
        default=None,
        description="The brain to start from, length 3·n; default: the genotype's own brain.",
    )
    settings: SimulationSettings = Field(default_factory=SimulationSettings)

    @field_validator("genotype")
    @classmethod
    def _is_a_genotype(cls, value: dict[str, Any]) -> dict[str, Any]:
        genotype_from_dict(value)  # raises a ValueError naming the place
        return value

    @model_validator(mode="after")
    def _weights_fit_the_body(self) -> _RobotJob:
        if self.inherited_weights is not None:
            expected = 3 * self.body().num_hinges
            if len(self.inherited_weights) != expected:
                raise ValueError(
                    f"inherited_weights: the body has {expected // 3} hinges, so 3·n = "
                    f"{expected} weights, got {len(self.inherited_weights)}"
                )
        return self

    def parsed_genotype(self) -> Genotype:
        return genotype_from_dict(self.genotype)

    def body(self) -> Body:
        """The developed body (pure and cheap: rewriting and decoding)."""
        return develop(self.parsed_genotype(), self.max_modules)

    def start_weights(self) -> list[float]:
        """The brain to start from, flat (3·n,): the given weights, else the genotype's brain."""
        if self.inherited_weights is not None:
            return list(self.inherited_weights)
        return [float(w) for w in self.body().brain_weights().reshape(-1)]


class LearningJob(_RobotJob):
    """Evolution + Learning: RevDEknn over one robot's brain, from the inherited weights."""

    learner: LearnerConfig = Field(default_factory=LearnerConfig)
    seed: Seed = Field(description="Seeds the learner's generator (the physics is deterministic).")

    def rng(self) -> np.random.Generator:
        return np.random.default_rng(np.random.SeedSequence(self.seed))


class EvaluationJob(_RobotJob):
    """Evolution Only: one evaluation of the inherited brain."""


class Trial(BaseModel):
    """One evaluated candidate brain.

    ``speed_m_s`` is None only if the objective gave a non-finite value; an unstable simulation
    has speed 0 and ``stable`` false (SPEC §4). ``predicted_speed_m_s`` is the surrogate's
    prediction, None for the initial population (generation 0).
    """

    model_config = _FROZEN

    generation: NonNegativeInt
    weights: list[float]
    speed_m_s: float | None
    predicted_speed_m_s: float | None
    stable: bool = True


class Timings(BaseModel):
    """Where a job's time went.

    ``wall_s``: the whole job, model building included; ``simulation_wall_s``: wall time inside
    the engine's batched rollouts; ``simulated_s``: physics time simulated, summed over every
    evaluation (evaluations × simulated time per evaluation).
    """

    model_config = _FROZEN

    wall_s: float = Field(ge=0.0)
    simulation_wall_s: float = Field(ge=0.0)
    simulated_s: float = Field(ge=0.0)


class _RobotResult(BaseModel):
    model_config = _FROZEN

    job_id: str | None = None
    valid: bool = Field(description="False when the body overlaps itself at rest: no fitness.")
    hinges: NonNegativeInt
    evaluations: NonNegativeInt
    unstable_evaluations: NonNegativeInt
    timings: Timings


class EvaluationResult(_RobotResult):
    """The inherited brain's speed; None when the body is invalid."""

    weights: list[float]
    speed_m_s: float | None
    stable: bool

    @property
    def fitness_m_s(self) -> float | None:
        return self.speed_m_s


class LearningResult(_RobotResult):
    """Everything one learning job found.

    ``trials`` every evaluation in order (empty for an invalid body or one without hinges);
    ``learned_weights`` the best trial's brain (the inherited one when nothing was learned);
    ``learning_delta_m_s`` = learned − inherited speed (SPEC §6). The speeds are None for an
    invalid body, which gets no fitness.
    """

    inherited_weights: list[float]
    learned_weights: list[float]
    inherited_speed_m_s: float | None
    learned_speed_m_s: float | None
    learning_delta_m_s: float | None
    trials: list[Trial]

    @property
    def fitness_m_s(self) -> float | None:
        return self.learned_speed_m_s


def finite_or_none(value: float) -> float | None:
    """A speed fit for JSON: non-finite values (a failed evaluation) become None."""
    return float(value) if math.isfinite(value) else None
