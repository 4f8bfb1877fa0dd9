"""The evolutionary loop's pure parts: seeding, parent and survivor selection, offspring planning.

Every random draw comes from a generator seeded from (run seed, generation, slot, purpose) with
``numpy.random.SeedSequence``, so a child's genotype depends only on the population it was bred
from and its slot, never on the order in which job results arrived (SPEC §8).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum
from typing import Literal

import numpy as np
import numpy.typing as npt

from evogait.core.body import Body
from evogait.core.genome import Genotype, Token, crossover, mutate, random_genotype


class Stream(IntEnum):
    """What a generator is for; part of its seed so that streams never overlap."""

    GENOTYPE = 0  # a random genotype of the initial population
    VARIATION = 1  # parent selection, crossover and mutation of one child
    JOB = 2  # the robot's evaluation or learning job
    SURVIVORS = 3  # survivor selection of one generation


def seed_sequence(seed: int, generation: int, slot: int, stream: Stream) -> np.random.SeedSequence:
    return np.random.SeedSequence(seed, spawn_key=(generation, slot, int(stream)))


def generator(seed: int, generation: int, slot: int, stream: Stream) -> np.random.Generator:
    """The generator for one (run seed, generation, slot, purpose)."""
    return np.random.default_rng(seed_sequence(seed, generation, slot, stream))


def robot_id(generation: int, slot: int, mu: int, lam: int) -> int:
    """Deterministic per-run robot id: 0..μ−1 at birth generation 0, then μ + λ·(g − 1) + slot."""
    return slot if generation == 0 else mu + lam * (generation - 1) + slot


@dataclass(frozen=True, slots=True)
class Individual:
    """A member of the population as selection sees it.

    ``fitness`` is speed in m/s (None for an invalid body); ``breeding`` is the genotype it
    passes on — its own, or with learned weights written back under Lamarckian evolution.
    """

    robot_id: int
    breeding: Genotype
    fitness: float | None

    @property
    def sort_key(self) -> tuple[int, float]:
        """Valid robots before invalid ones, then by speed."""
        return (0, 0.0) if self.fitness is None else (1, self.fitness)


def better(a: Individual, b: Individual) -> bool:
    """True when ``a`` wins against ``b`` (a tie goes to ``a``, the first drawn)."""
    return a.sort_key >= b.sort_key


def binary_tournament(population: Sequence[Individual], rng: np.random.Generator) -> Individual:
    """Two participants drawn with replacement; the fitter wins."""
    i, j = rng.integers(len(population), size=2)
    a, b = population[int(i)], population[int(j)]
    return a if better(a, b) else b


def select_parents(
    population: Sequence[Individual], rng: np.random.Generator
) -> tuple[Individual, Individual]:
    """Two distinct parents, each by binary tournament (SPEC §6)."""
    if len(population) < 2:
        raise ValueError("parent selection needs at least two individuals")
    first = binary_tournament(population, rng)
    while True:
        second = binary_tournament(population, rng)
        if second.robot_id != first.robot_id:
            return first, second


@dataclass(frozen=True, slots=True)
class VariationParams:
    mutation_probability: float = 0.8
    crossover_probability: float = 0.8


@dataclass(frozen=True, slots=True)
class Offspring:
    slot: int
    genotype: Genotype
    parent1_id: int
    parent2_id: int


def breed(
    population: Sequence[Individual],
    rng: np.random.Generator,
    slot: int,
    params: VariationParams,
) -> Offspring:
    """One child: tournament parents, crossover with p_c (else a copy), mutation with p_m."""
    first, second = select_parents(population, rng)
    if rng.random() < params.crossover_probability:
        child = crossover(first.breeding, second.breeding, rng)
    else:
        child = first.breeding
    if rng.random() < params.mutation_probability:
        child = mutate(child, rng)
    return Offspring(slot, child, first.robot_id, second.robot_id)


def plan_offspring(
    population: Sequence[Individual],
    seed: int,
    generation: int,
    lam: int,
    params: VariationParams,
) -> list[Offspring]:
    """The λ children of ``generation``, each from its own (seed, generation, slot) stream."""
    return [
        breed(population, generator(seed, generation, slot, Stream.VARIATION), slot, params)
        for slot in range(lam)
    ]


def initial_genotypes(seed: int, mu: int) -> list[Genotype]:
    return [random_genotype(generator(seed, 0, slot, Stream.GENOTYPE)) for slot in range(mu)]


SurvivorSelection = Literal["tournament", "truncation"]


def select_survivors(
    candidates: Sequence[Individual],
    mu: int,
    rng: np.random.Generator,
    method: SurvivorSelection = "tournament",
) -> list[Individual]:
    """μ distinct survivors of parents + offspring, ranked best first.

    Tournament: repeated binary tournaments (with replacement) among those not yet chosen.
    Truncation: the μ best. Ties keep the lower robot id first, so the order is deterministic.
    """
    if mu > len(candidates):
        raise ValueError(f"cannot keep {mu} survivors out of {len(candidates)}")
    if method == "truncation":
        chosen = list(candidates)
    else:
        pool = list(candidates)
        chosen = []
        while len(chosen) < mu:
            winner = binary_tournament(pool, rng)
            pool.remove(winner)
            chosen.append(winner)
    return rank(chosen)[:mu]


def rank(individuals: Sequence[Individual]) -> list[Individual]:
    """Best first; invalid bodies last; ties by robot id."""
    return sorted(individuals, key=lambda ind: (-ind.sort_key[0], -ind.sort_key[1], ind.robot_id))


def write_back(genotype: Genotype, body: Body, learned: npt.NDArray[np.float64]) -> Genotype:
    """Lamarckian inheritance: each hinge token takes the learned weights of its first hinge.

    ``learned`` has shape (n_hinges, 3) in decode order. A token that made several hinges (a rule
    rewritten many times) takes the weights of the first hinge decoded from it; tokens that made
    no hinge are unchanged.
    """
    learned = np.asarray(learned, dtype=np.float64).reshape(-1, 3)
    if learned.shape[0] != body.num_hinges:
        raise ValueError(f"expected weights for {body.num_hinges} hinges, got {learned.shape[0]}")
    rules = {name: list(rule) for name, rule in genotype.rules.items()}
    seen: set[tuple[str, int]] = set()
    for row, index in enumerate(body.hinge_indices):
        origin = body.modules[index].origin
        if origin is None or origin in seen:
            continue
        seen.add(origin)
        name, position = origin
        clipped = np.clip(learned[row], -1.0, 1.0)
        rules[name][position] = Token(
            rules[name][position].symbol, (float(clipped[0]), float(clipped[1]), float(clipped[2]))
        )
    return Genotype({name: tuple(rule) for name, rule in rules.items()})
