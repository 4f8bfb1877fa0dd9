"""RevDEknn (SPEC §5): the transform, the budget, the surrogate, elitism, determinism, NaN."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.neighbors import KNeighborsRegressor

from evogait.core import revdeknn
from evogait.core.revdeknn import (
    FloatArray,
    Progress,
    RevDEParams,
    ask,
    init,
    inverse_transform,
    reversible_transform,
    run,
    tell,
    transform_matrix,
    transformed_candidates,
)

D = 6


def negated_sphere(weights: FloatArray) -> FloatArray:
    """A smooth objective to maximise, peaked at 0.3 in every coordinate."""
    return np.asarray(-np.sum((weights - 0.3) ** 2, axis=1), dtype=np.float64)


class Recorder:
    """An objective that remembers every batch it was asked to evaluate."""

    def __init__(self) -> None:
        self.batches: list[FloatArray] = []

    def __call__(self, weights: FloatArray) -> FloatArray:
        self.batches.append(weights.copy())
        return negated_sphere(weights)


def test_transform_is_the_three_update_equations() -> None:
    rng = np.random.default_rng(1)
    x1, x2, x3 = (rng.uniform(-1, 1, (5, D)) for _ in range(3))
    F = 0.5
    y1, y2, y3 = reversible_transform(x1, x2, x3, F)
    expected_y1 = x1 + F * (x2 - x3)
    expected_y2 = x2 + F * (x3 - expected_y1)
    expected_y3 = x3 + F * (expected_y1 - expected_y2)
    np.testing.assert_allclose(y1, expected_y1, rtol=0, atol=1e-15)
    np.testing.assert_allclose(y2, expected_y2, rtol=0, atol=1e-15)
    np.testing.assert_allclose(y3, expected_y3, rtol=0, atol=1e-15)


def test_transform_matrix_for_the_default_f_is_invertible() -> None:
    F = revdeknn.DEFAULT_SCALING_FACTOR
    R = transform_matrix(F)
    # Substituting y1 into y2 and y1, y2 into y3 by hand (the paper's matrix R).
    by_hand = np.array(
        [
            [1.0, F, -F],
            [-F, 1.0 - F**2, F + F**2],
            [F + F**2, -F + F**2 + F**3, 1.0 - 2 * F**2 - F**3],
        ]
    )
    np.testing.assert_allclose(R, by_hand, atol=1e-15)
    # Three shears: the determinant is exactly one, so R is invertible.
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)
    rng = np.random.default_rng(2)
    x1, x2, x3 = (rng.uniform(-1, 1, (4, D)) for _ in range(3))
    xs = (x1, x2, x3)
    back = inverse_transform(*reversible_transform(x1, x2, x3, F), F)
    for original, recovered in zip(xs, back, strict=True):
        np.testing.assert_allclose(recovered, original, atol=1e-14)


@settings(max_examples=50, deadline=None)
@given(F=st.floats(0.01, 2.0), seed=st.integers(0, 2**32 - 1))
def test_inverse_undoes_the_transform_for_any_f(F: float, seed: int) -> None:
    rng = np.random.default_rng(seed)
    x1, x2, x3 = (rng.uniform(-1, 1, (3, 4)) for _ in range(3))
    xs = (x1, x2, x3)
    back = inverse_transform(*reversible_transform(x1, x2, x3, F), F)
    for original, recovered in zip(xs, back, strict=True):
        np.testing.assert_allclose(recovered, original, atol=1e-12)


def test_candidates_are_crossed_with_their_parents_and_clipped() -> None:
    rng = np.random.default_rng(3)
    population = rng.uniform(-1, 1, (8, D))
    candidates = transformed_candidates(population, np.random.default_rng(4), RevDEParams())
    assert candidates.shape == (24, D)
    assert np.all(np.abs(candidates) <= 1.0)
    # With CR = 0 every coordinate comes from the parent: y1 rows are exactly x1.
    copies = transformed_candidates(
        population, np.random.default_rng(4), RevDEParams(crossover_rate=0.0)
    )
    np.testing.assert_array_equal(copies[:8], population)
    # With CR = 1 nothing comes from the parents: y1 is the clipped transform of x1 and the same
    # permutations the function draws.
    perm_rng = np.random.default_rng(5)
    x2 = population[perm_rng.permutation(8)]
    x3 = population[perm_rng.permutation(8)]
    pure = transformed_candidates(
        population, np.random.default_rng(5), RevDEParams(crossover_rate=1.0)
    )
    y1, y2, y3 = reversible_transform(population, x2, x3, 0.5)
    np.testing.assert_array_equal(pure, np.clip(np.concatenate([y1, y2, y3]), -1, 1))


def test_default_budget_is_250_and_row_zero_is_the_inherited_brain() -> None:
    inherited = np.random.default_rng(6).uniform(-1, 1, D)
    objective = Recorder()
    result = run(objective, inherited, np.random.default_rng(7))
    sizes = [len(batch) for batch in objective.batches]
    assert sizes == [25] * 10  # one objective call per generation
    assert result.evaluations == 250 == RevDEParams().budget
    first = objective.batches[0]
    np.testing.assert_array_equal(first[0], inherited)
    assert np.all(np.abs(first) <= 1.0)
    assert not np.any(np.all(first[1:] == inherited, axis=1))
    assert result.inherited_speed == negated_sphere(inherited[None, :])[0]
    np.testing.assert_array_equal(result.trials.weights, np.concatenate(objective.batches))
    np.testing.assert_array_equal(result.trials.generation, np.repeat(np.arange(10), 25))
    assert np.all(np.isnan(result.trials.predicted[:25]))
    assert np.all(np.isfinite(result.trials.predicted[25:]))


@pytest.mark.parametrize(("n", "g"), [(4, 1), (5, 3), (12, 4), (25, 2)])
def test_budget_is_n_plus_g_minus_one_times_n(n: int, g: int) -> None:
    params = RevDEParams(population_size=n, generations=g)
    result = run(negated_sphere, np.zeros(D), np.random.default_rng(8), params)
    assert result.evaluations == n + (g - 1) * n == params.budget


def test_initial_noise_has_the_configured_spread() -> None:
    params = RevDEParams(population_size=25, generations=1)
    result = run(negated_sphere, np.zeros(200), np.random.default_rng(9), params)
    rows = result.trials.weights[1:]
    inside = rows[np.abs(rows) < 1.0]  # the unclipped draws
    # A N(0, 0.5²) truncated at ±1 (2 sd) has sd 0.440; clipping puts the rest on the bounds.
    assert inside.std() == pytest.approx(0.440, abs=0.02)
    assert np.mean(np.abs(rows) == 1.0) == pytest.approx(0.0455, abs=0.01)
    silent = run(
        negated_sphere,
        np.full(D, 0.2),
        np.random.default_rng(9),
        RevDEParams(init_noise=0.0, generations=1),
    )
    np.testing.assert_array_equal(silent.trials.weights, np.full((25, D), 0.2))


def test_surrogate_is_fitted_on_every_candidate_evaluated_before() -> None:
    params = RevDEParams(population_size=8, generations=5)
    result = run(negated_sphere, np.zeros(D), np.random.default_rng(10), params)
    trials = result.trials
    for g in range(1, params.generations):
        seen = trials.generation < g
        now = trials.generation == g
        model = KNeighborsRegressor(n_neighbors=3).fit(trials.weights[seen], trials.speeds[seen])
        np.testing.assert_allclose(
            trials.predicted[now], model.predict(trials.weights[now]), atol=1e-12
        )


def test_ask_keeps_the_n_best_predicted_of_the_3n_candidates() -> None:
    params = RevDEParams(population_size=6)
    state, proposal = init(np.zeros(D), np.random.default_rng(11), params)
    state = tell(state, proposal, negated_sphere(proposal.weights), params)
    chosen = ask(state, np.random.default_rng(12), params)
    every = transformed_candidates(state.population, np.random.default_rng(12), params)
    model = KNeighborsRegressor(n_neighbors=3).fit(state.trials.weights, state.trials.speeds)
    predicted = model.predict(every)
    order = np.argsort(-predicted, kind="stable")[:6]
    np.testing.assert_array_equal(chosen.weights, every[order])
    assert chosen.predicted.min() >= np.delete(predicted, order).max()


def test_best_speed_never_decreases_and_population_is_elitist() -> None:
    reports: list[Progress] = []
    result = run(
        negated_sphere, np.full(D, -0.9), np.random.default_rng(13), progress=reports.append
    )
    best = [r.best_speed for r in reports]
    assert [r.generation for r in reports] == list(range(10))
    assert [r.evaluations for r in reports] == list(range(25, 251, 25))
    assert all(b >= a for a, b in itertools.pairwise(best))
    assert best[-1] == result.best_speed == result.trials.speeds.max()
    assert result.best_speed > result.inherited_speed  # it learns on a smooth objective
    np.testing.assert_array_equal(
        result.best_weights, result.trials.weights[np.argmax(result.trials.speeds)]
    )


def test_population_is_the_best_n_of_old_and_new() -> None:
    params = RevDEParams(population_size=5)
    state, proposal = init(np.zeros(D), np.random.default_rng(14), params)
    state = tell(state, proposal, negated_sphere(proposal.weights), params)
    old = state.population
    proposal = ask(state, np.random.default_rng(15), params)
    new_speeds = negated_sphere(proposal.weights)
    after = tell(state, proposal, new_speeds, params)
    pool = np.concatenate([old, proposal.weights])
    speeds = negated_sphere(pool)
    np.testing.assert_array_equal(np.sort(after.scores), np.sort(speeds)[-5:])
    for row in after.population:
        assert np.any(np.all(pool == row, axis=1))


def test_same_seed_gives_the_same_trials_and_another_seed_does_not() -> None:
    inherited = np.linspace(-0.5, 0.5, D)
    a = run(negated_sphere, inherited, np.random.default_rng(16))
    b = run(negated_sphere, inherited, np.random.default_rng(16))
    c = run(negated_sphere, inherited, np.random.default_rng(17))
    np.testing.assert_array_equal(a.trials.weights, b.trials.weights)
    np.testing.assert_array_equal(a.trials.speeds, b.trials.speeds)
    np.testing.assert_array_equal(a.trials.predicted, b.trials.predicted)
    assert not np.array_equal(a.trials.weights, c.trials.weights)


def test_nan_counts_as_worst_and_learning_goes_on() -> None:
    def half_broken(weights: FloatArray) -> FloatArray:
        speeds = negated_sphere(weights)
        return np.where(weights[:, 0] > 0.0, np.nan, speeds)

    reports: list[Progress] = []
    result = run(half_broken, np.full(D, -0.2), np.random.default_rng(18), progress=reports.append)
    assert result.evaluations == 250
    speeds = result.trials.speeds
    assert np.isnan(speeds).any()  # the failures are kept as trials
    assert np.isfinite(result.best_speed)
    assert result.best_speed == np.nanmax(speeds)
    assert result.best_weights[0] <= 0.0
    assert np.all(np.isfinite(result.trials.predicted[25:]))  # the surrogate is still fitted
    best = [r.best_speed for r in reports]
    assert all(b >= a for a, b in itertools.pairwise(best))


def test_nan_never_displaces_a_finite_speed_from_the_population() -> None:
    params = RevDEParams(population_size=5)
    state, proposal = init(np.zeros(D), np.random.default_rng(19), params)
    state = tell(state, proposal, negated_sphere(proposal.weights), params)
    proposal = ask(state, np.random.default_rng(20), params)
    after = tell(state, proposal, np.full(5, np.nan), params)
    order = np.argsort(-state.scores, kind="stable")
    np.testing.assert_array_equal(after.population, state.population[order])
    assert np.all(np.isfinite(after.scores))


def test_all_nan_objective_keeps_the_inherited_brain() -> None:
    inherited = np.full(D, 0.1)
    result = run(
        lambda w: np.full(len(w), np.nan),
        inherited,
        np.random.default_rng(21),
        RevDEParams(population_size=4, generations=3),
    )
    assert result.evaluations == 12
    assert np.isnan(result.best_speed) and np.isnan(result.inherited_speed)
    np.testing.assert_array_equal(result.best_weights, inherited)


def test_variants_without_the_surrogate() -> None:
    random_pick = RevDEParams(population_size=6, generations=4, selection="random")
    every = RevDEParams(population_size=6, generations=4, selection="all")
    a = run(negated_sphere, np.zeros(D), np.random.default_rng(22), random_pick)
    b = run(negated_sphere, np.zeros(D), np.random.default_rng(22), every)
    assert a.evaluations == 6 + 3 * 6 == random_pick.budget
    assert b.evaluations == 6 + 3 * 18 == every.budget
    assert np.all(np.isnan(a.trials.predicted)) and np.all(np.isnan(b.trials.predicted))


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("population_size", 3),
        ("population_size", 4.0),
        ("scaling_factor", 0.0),
        ("scaling_factor", -0.5),
        ("scaling_factor", float("nan")),
        ("crossover_rate", 1.5),
        ("crossover_rate", -0.1),
        ("neighbours", 0),
        ("generations", 0),
        ("init_noise", -0.1),
        ("selection", "best"),
    ],
)
def test_invalid_parameters_name_the_parameter(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=rf"^{field}: "):
        RevDEParams(**{field: value})  # type: ignore[arg-type]


def test_bad_inputs_are_rejected() -> None:
    rng = np.random.default_rng(23)
    with pytest.raises(ValueError, match=r"^inherited_weights: "):
        run(negated_sphere, np.zeros(0), rng)
    with pytest.raises(ValueError, match=r"^inherited_weights: "):
        run(negated_sphere, np.zeros((2, 3)), rng)
    with pytest.raises(ValueError, match=r"^inherited_weights: "):
        run(negated_sphere, np.full(D, 1.5), rng)
    with pytest.raises(ValueError, match=r"^objective: "):
        run(lambda w: np.zeros(len(w) + 1), np.zeros(D), rng)
    state, _ = init(np.zeros(D), rng, RevDEParams())
    with pytest.raises(ValueError, match=r"^state: "):
        ask(state, rng, RevDEParams())
