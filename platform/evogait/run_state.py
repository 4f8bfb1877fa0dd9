"""One run's evolutionary loop as an explicit state machine, free of I/O.

A run moves generation by generation: ``plan`` the robots of the current generation (random
genotypes at generation 0, children of the population after), hand out their jobs, ``accept``
results in any order, and when every robot of the generation has one, ``close_generation``
selects the survivors and yields what must be committed with the checkpoint. The coordinator
owns the I/O around it; a run rebuilt from its last checkpoint and the robots recorded since
replays exactly the same draws (SPEC §8), because every draw is seeded from (run seed,
generation, slot).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Final

import numpy as np

from evogait.config import RunConfig
from evogait.core.body import develop
from evogait.core.evolution import (
    Individual,
    Stream,
    generator,
    initial_genotypes,
    plan_offspring,
    rank,
    robot_id,
    select_survivors,
    write_back,
)
from evogait.core.genome import Genotype, genotype_from_dict, genotype_to_dict
from evogait.jobs import EvaluationJob, EvaluationResult, LearningJob, LearningResult

CHECKPOINT_FORMAT: Final = "evogait-checkpoint/1"

JobResult = LearningResult | EvaluationResult
Job = LearningJob | EvaluationJob


@dataclass(frozen=True, slots=True)
class PlannedRobot:
    """A robot of the current generation, before or after its job."""

    robot_id: int
    generation: int
    slot: int
    genotype: Genotype
    parent1_id: int | None = None
    parent2_id: int | None = None


@dataclass(frozen=True, slots=True)
class Outcome:
    """What selection needs of a finished robot (speeds in m/s; None for an invalid body)."""

    robot_id: int
    fitness: float | None
    learned_weights: tuple[float, ...] | None = None


@dataclass(frozen=True, slots=True)
class GenerationSummary:
    """Population statistics of a closed generation (survivors only; invalid bodies excluded)."""

    generation: int
    population: list[tuple[int, int]]  # (robot_id, rank), best first
    mean_fitness: float | None
    max_fitness: float | None
    mean_learning_delta: float | None
    checkpoint: str


@dataclass
class RunState:
    """The live state of one run; see the module docstring for the cycle."""

    run_id: int
    config: RunConfig
    generation: int = 0
    population: list[Individual] = field(default_factory=list)
    # Learning deltas of the population's members (m/s), for the generation statistics.
    population_deltas: dict[int, float | None] = field(default_factory=dict)
    planned: dict[int, PlannedRobot] = field(default_factory=dict)
    outcomes: dict[int, Outcome] = field(default_factory=dict)
    deltas: dict[int, float | None] = field(default_factory=dict)

    # ---------------------------------------------------------------- planning

    @property
    def finished(self) -> bool:
        return self.generation > self.config.evolution.generations

    def plan(self) -> list[PlannedRobot]:
        """The robots born in the current generation (deterministic for a given population)."""
        evo = self.config.evolution
        mu, lam = evo.population_size, evo.offspring_size
        if self.generation == 0:
            robots = [
                PlannedRobot(robot_id(0, slot, mu, lam), 0, slot, genotype)
                for slot, genotype in enumerate(initial_genotypes(self.config.seed, mu))
            ]
        else:
            children = plan_offspring(
                self.population, self.config.seed, self.generation, lam, evo.variation
            )
            robots = [
                PlannedRobot(
                    robot_id(self.generation, c.slot, mu, lam),
                    self.generation,
                    c.slot,
                    c.genotype,
                    c.parent1_id,
                    c.parent2_id,
                )
                for c in children
            ]
        self.planned = {r.robot_id: r for r in robots}
        self.outcomes = {}
        self.deltas = {}
        return robots

    def job(self, robot: PlannedRobot) -> Job:
        """The self-contained job of one robot; its seed is (run seed, generation, slot, JOB)."""
        common: dict[str, Any] = {
            "job_id": f"{self.run_id}:{robot.robot_id}",
            "genotype": genotype_to_dict(robot.genotype),
            "max_modules": self.config.evolution.max_modules,
            "settings": self.config.simulation,
        }
        if not self.config.learns:
            return EvaluationJob(**common)
        seed = [self.config.seed, robot.generation, robot.slot, int(Stream.JOB)]
        return LearningJob(**common, learner=self.config.learner, seed=seed)

    # ---------------------------------------------------------------- results

    def accept(self, robot_id_: int, result: JobResult) -> bool:
        """Take one job result; False when it is a duplicate or not of this generation."""
        if robot_id_ not in self.planned or robot_id_ in self.outcomes:
            return False
        learned: tuple[float, ...] | None = None
        delta: float | None = None
        if isinstance(result, LearningResult):
            learned = tuple(result.learned_weights)
            delta = result.learning_delta_m_s
        self.outcomes[robot_id_] = Outcome(robot_id_, result.fitness_m_s, learned)
        self.deltas[robot_id_] = delta
        return True

    def accept_outcome(self, outcome: Outcome, learning_delta: float | None) -> None:
        """Take a result recorded before a restart (from the lineage database)."""
        if outcome.robot_id in self.planned:
            self.outcomes[outcome.robot_id] = outcome
            self.deltas[outcome.robot_id] = learning_delta

    @property
    def generation_complete(self) -> bool:
        return bool(self.planned) and len(self.outcomes) == len(self.planned)

    def _breeding_genotype(self, robot: PlannedRobot, outcome: Outcome) -> Genotype:
        if self.config.mode != "lamarckian" or outcome.learned_weights is None:
            return robot.genotype
        body = develop(robot.genotype, self.config.evolution.max_modules)
        weights = np.asarray(outcome.learned_weights, dtype=np.float64).reshape(-1, 3)
        return write_back(robot.genotype, body, weights)

    def close_generation(self) -> GenerationSummary:
        """Select the survivors, advance to the next generation, return what to commit."""
        if not self.generation_complete:
            raise RuntimeError("close_generation before every robot has a result")
        newborn = [
            Individual(
                rid, self._breeding_genotype(robot, self.outcomes[rid]), self.outcomes[rid].fitness
            )
            for rid, robot in self.planned.items()
        ]
        evo = self.config.evolution
        if self.generation == 0:
            survivors = rank(newborn)
        else:
            rng = generator(self.config.seed, self.generation, 0, Stream.SURVIVORS)
            survivors = select_survivors(
                [*self.population, *newborn], evo.population_size, rng, evo.survivor_selection
            )
        population_deltas = {**self.population_deltas, **self.deltas}
        summary = GenerationSummary(
            generation=self.generation,
            population=[(ind.robot_id, position) for position, ind in enumerate(survivors)],
            mean_fitness=_mean([ind.fitness for ind in survivors]),
            max_fitness=_max([ind.fitness for ind in survivors]),
            mean_learning_delta=_mean([population_deltas.get(ind.robot_id) for ind in survivors]),
            checkpoint=encode_checkpoint(self.generation, survivors, population_deltas),
        )
        self.population = survivors
        self.population_deltas = {
            ind.robot_id: population_deltas.get(ind.robot_id) for ind in survivors
        }
        self.generation += 1
        self.planned, self.outcomes, self.deltas = {}, {}, {}
        return summary

    # ---------------------------------------------------------------- checkpoints

    def restore(self, checkpoint: str) -> None:
        """Continue after the generation stored in ``checkpoint``."""
        generation, population, deltas = decode_checkpoint(checkpoint)
        self.generation = generation + 1
        self.population = population
        self.population_deltas = deltas
        self.planned, self.outcomes, self.deltas = {}, {}, {}


def _finite(values: Sequence[float | None]) -> list[float]:
    return [v for v in values if v is not None and math.isfinite(v)]


def _mean(values: Sequence[float | None]) -> float | None:
    finite = _finite(values)
    return sum(finite) / len(finite) if finite else None


def _max(values: Sequence[float | None]) -> float | None:
    finite = _finite(values)
    return max(finite) if finite else None


def encode_checkpoint(
    generation: int, population: Sequence[Individual], deltas: dict[int, float | None]
) -> str:
    """The EA state after ``generation``: survivors with their breeding genotypes and fitness.

    There is no generator state to store: every draw is re-derived from (run seed, generation,
    slot), so the survivors are the whole state.
    """
    return json.dumps(
        {
            "format": CHECKPOINT_FORMAT,
            "generation": generation,
            "rng": "SeedSequence(run seed, spawn_key=(generation, slot, stream))",
            "population": [
                {
                    "robot_id": ind.robot_id,
                    "fitness": ind.fitness,
                    "learning_delta": deltas.get(ind.robot_id),
                    "breeding": genotype_to_dict(ind.breeding),
                }
                for ind in population
            ],
        },
        allow_nan=False,
    )


def decode_checkpoint(text: str) -> tuple[int, list[Individual], dict[int, float | None]]:
    document = json.loads(text)
    if document.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"checkpoint: unknown format {document.get('format')!r}")
    population = [
        Individual(
            int(item["robot_id"]),
            genotype_from_dict(item["breeding"]),
            None if item["fitness"] is None else float(item["fitness"]),
        )
        for item in document["population"]
    ]
    deltas = {int(item["robot_id"]): item.get("learning_delta") for item in document["population"]}
    return int(document["generation"]), population, deltas
