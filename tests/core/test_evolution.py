"""Selection, offspring planning, seeding and Lamarckian write-back."""

from __future__ import annotations

import numpy as np
import pytest

from evogait.core.body import develop
from evogait.core.evolution import (
    Individual,
    Stream,
    VariationParams,
    binary_tournament,
    generator,
    initial_genotypes,
    plan_offspring,
    rank,
    robot_id,
    select_parents,
    select_survivors,
    write_back,
)
from evogait.core.genome import Genotype, genotype_from_dict


def population(fitnesses: list[float | None]) -> list[Individual]:
    genotypes = initial_genotypes(seed=1, mu=len(fitnesses))
    return [Individual(i, g, f) for i, (g, f) in enumerate(zip(genotypes, fitnesses, strict=True))]


def test_robot_ids_are_dense_and_deterministic() -> None:
    mu, lam = 50, 25
    ids = [robot_id(0, s, mu, lam) for s in range(mu)]
    ids += [robot_id(g, s, mu, lam) for g in range(1, 31) for s in range(lam)]
    assert ids == list(range(800))


def test_streams_are_independent() -> None:
    draws = {
        (g, s, stream): generator(7, g, s, stream).integers(2**62)
        for g in range(3)
        for s in range(3)
        for stream in Stream
    }
    assert len(set(draws.values())) == len(draws)
    assert generator(7, 1, 2, Stream.JOB).integers(2**62) == draws[(1, 2, Stream.JOB)]


def test_tournament_returns_the_fitter_participant() -> None:
    pop = population([0.1, 0.5, None, 0.3])
    rng = np.random.default_rng(0)
    for _ in range(200):
        state = rng.bit_generator.state
        i, j = rng.integers(len(pop), size=2)
        rng.bit_generator.state = state
        winner = binary_tournament(pop, rng)
        assert winner in (pop[int(i)], pop[int(j)])
        assert winner.sort_key == max(pop[int(i)].sort_key, pop[int(j)].sort_key)


def test_invalid_bodies_rank_below_every_valid_one() -> None:
    ranked = rank(population([None, 0.0, -0.0, 0.2, None]))
    assert [ind.fitness for ind in ranked][:3] == [0.2, 0.0, 0.0]
    assert [ind.fitness for ind in ranked][3:] == [None, None]


def test_parents_are_distinct_individuals() -> None:
    pop = population([0.9, 0.0])  # the fit one wins most tournaments
    rng = np.random.default_rng(3)
    for _ in range(100):
        a, b = select_parents(pop, rng)
        assert a.robot_id != b.robot_id


@pytest.mark.parametrize("method", ["tournament", "truncation"])
def test_survivors_are_mu_distinct_individuals_ranked(method: str) -> None:
    pop = population([float(x) for x in np.random.default_rng(5).random(75)])
    survivors = select_survivors(pop, 50, np.random.default_rng(9), method)  # type: ignore[arg-type]
    assert len({s.robot_id for s in survivors}) == 50
    fits = [s.fitness for s in survivors]
    assert fits == sorted(fits, reverse=True)  # type: ignore[type-var]


def test_truncation_keeps_the_best() -> None:
    pop = population([0.3, None, 0.9, 0.1, 0.5])
    kept = select_survivors(pop, 3, np.random.default_rng(0), "truncation")
    assert [s.fitness for s in kept] == [0.9, 0.5, 0.3]


def test_tournament_survival_favours_the_fit() -> None:
    fitness = [float(x) for x in range(75)]
    counts = np.zeros(75)
    for seed in range(40):
        for s in select_survivors(population(fitness), 50, np.random.default_rng(seed)):  # type: ignore[arg-type]
            counts[s.robot_id] += 1
    assert counts[-10:].mean() > counts[:10].mean()


def test_offspring_plan_is_deterministic_per_slot() -> None:
    pop = population([float(x) for x in np.linspace(0, 1, 50)])
    params = VariationParams()
    plan = plan_offspring(pop, seed=11, generation=4, lam=25, params=params)
    assert plan == plan_offspring(pop, seed=11, generation=4, lam=25, params=params)
    assert [o.slot for o in plan] == list(range(25))
    assert all(o.parent1_id != o.parent2_id for o in plan)
    # The same slot in another generation or seed breeds differently.
    assert plan != plan_offspring(pop, seed=11, generation=5, lam=25, params=params)
    assert plan != plan_offspring(pop, seed=12, generation=4, lam=25, params=params)


def test_no_variation_copies_the_first_parent() -> None:
    pop = population([float(x) for x in np.linspace(0, 1, 10)])
    by_id = {ind.robot_id: ind for ind in pop}
    plan = plan_offspring(pop, 2, 1, 10, VariationParams(0.0, 0.0))
    assert all(o.genotype == by_id[o.parent1_id].breeding for o in plan)


def test_write_back_sets_the_first_hinge_of_each_token() -> None:
    genotype = genotype_from_dict(
        {
            "format": "evogait-lsystem/1",
            "rules": {
                "C": ["C", "addf", {"AJ1": [0.1, 0.1, 0.1]}, "addf", {"AJ2": [0.2, 0.2, 0.2]}],
                "B": [],
                "AJ1": ["addf", {"AJ1": [0.3, 0.3, 0.3]}],
                "AJ2": ["addf", "B"],
            },
        }
    )
    body = develop(genotype)
    learned = np.arange(body.num_hinges * 3, dtype=float).reshape(-1, 3) / 100
    child = write_back(genotype, body, learned)
    origins = [body.modules[i].origin for i in body.hinge_indices]
    first_row = {o: row for row, o in reversed(list(enumerate(origins)))}
    for (name, position), row in first_row.items():
        assert child.rules[name][position].weights == tuple(learned[row])
    # Decoding the written-back genotype reproduces the learned brain where tokens are unique.
    again = develop(child)
    assert again.cells() == body.cells()
    for row, origin in enumerate(origins):
        assert tuple(again.brain_weights()[row]) == tuple(learned[first_row[origin]])  # type: ignore[index]


def test_write_back_rejects_a_brain_of_the_wrong_size() -> None:
    genotype: Genotype = initial_genotypes(3, 1)[0]
    body = develop(genotype)
    with pytest.raises(ValueError, match="hinges"):
        write_back(genotype, body, np.zeros((body.num_hinges + 1, 3)))
