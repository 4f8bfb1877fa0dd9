"""RevDEknn against random search on standard objectives in 30 dimensions, at the same budget.

Both maximise the negated function over [-1, 1]^30. The optimum is shifted to a random point so
that neither the origin nor the bounds are special; RevDEknn starts from a random "inherited"
point, as a newborn robot would; random search draws its whole budget uniformly in the box.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from evogait.core.revdeknn import FloatArray, RevDEParams, run

DIMENSION = 30
SEEDS = range(10)
Objective = Callable[[FloatArray], FloatArray]


def negated_sphere(optimum: FloatArray) -> Objective:
    def objective(weights: FloatArray) -> FloatArray:
        return np.asarray(-np.sum((weights - optimum) ** 2, axis=1), dtype=np.float64)

    return objective


def negated_rastrigin(optimum: FloatArray) -> Objective:
    """Rastrigin on x = 2.56·(w − optimum), i.e. |x| up to about 3.8: many local optima."""

    def objective(weights: FloatArray) -> FloatArray:
        x = 2.56 * (weights - optimum)
        value = 10.0 * DIMENSION + np.sum(x**2 - 10.0 * np.cos(2.0 * np.pi * x), axis=1)
        return np.asarray(-value, dtype=np.float64)

    return objective


def random_search(objective: Objective, budget: int, rng: np.random.Generator) -> float:
    """The best of ``budget`` points drawn uniformly in the box."""
    return float(objective(rng.uniform(-1.0, 1.0, (budget, DIMENSION))).max())


def local_random_search(
    objective: Objective, inherited: FloatArray, budget: int, rng: np.random.Generator
) -> float:
    """The best of ``budget`` draws from the learner's initial distribution around ``inherited``."""
    noise = rng.normal(0.0, 0.5, (budget, DIMENSION))
    return float(objective(np.clip(inherited + noise, -1.0, 1.0)).max())


@pytest.mark.parametrize("make", [negated_sphere, negated_rastrigin])
def test_revdeknn_beats_random_search_on_nine_of_ten_seeds(
    make: Callable[[FloatArray], Objective],
) -> None:
    params = RevDEParams()
    wins = local_wins = 0
    for seed in SEEDS:
        problem_rng = np.random.default_rng([seed, 0])
        objective = make(problem_rng.uniform(-0.5, 0.5, DIMENSION))
        inherited = problem_rng.uniform(-1.0, 1.0, DIMENSION)
        learned = run(objective, inherited, np.random.default_rng([seed, 1]), params)
        assert learned.evaluations == params.budget == 250
        baseline = random_search(objective, params.budget, np.random.default_rng([seed, 2]))
        wins += learned.best_speed > baseline
        local = local_random_search(
            objective, inherited, params.budget, np.random.default_rng([seed, 3])
        )
        local_wins += learned.best_speed > local
    assert wins >= 9
    assert local_wins >= 9
