"""RevDEknn: reversible differential evolution with a K-nearest-neighbour surrogate (SPEC §5).

The learner improves one robot's CPG weights, a flat vector of d = 3·n values in [-1, 1] (n
hinges, rows ``(w_xy, w_yx, w_xo)`` flattened in decode order). It MAXIMISES the objective, a
function from an (m, d) array of weight vectors to m speeds (m/s), so that one call evaluates a
whole generation as one batch. Non-finite values from the objective (NaN from a failed
simulation) count as the worst possible speed: they never enter the population while a finite
speed is available, and learning goes on.

The strategy is explicit state in, state out, in the ask/tell style: :func:`init` evaluates
nothing and returns the initial population to evaluate; :func:`tell_initial` records its speeds;
:func:`ask` proposes the next generation's candidates and :func:`tell` records their speeds.
:func:`run` is the driver that wires these to an objective within the evaluation budget
N + (G − 1)·N (250 with the paper's values).

No global random state: every stochastic function takes a ``numpy.random.Generator``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Final, Literal

import numpy as np
import numpy.typing as npt
from sklearn.neighbors import KNeighborsRegressor

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

# The paper's values (Table I) and SPEC §5.
DEFAULT_POPULATION_SIZE: Final = 25
DEFAULT_SCALING_FACTOR: Final = 0.5
DEFAULT_CROSSOVER_RATE: Final = 0.9
DEFAULT_NEIGHBOURS: Final = 3
DEFAULT_GENERATIONS: Final = 10
DEFAULT_INIT_NOISE: Final = 0.5
WEIGHT_LOW: Final = -1.0
WEIGHT_HIGH: Final = 1.0
# The smallest population for which two permutations of it give distinct triples often enough to
# be worth running; below it the transform mostly produces copies.
MIN_POPULATION_SIZE: Final = 4

Objective = Callable[[FloatArray], FloatArray]
"""Weights (m, d) → speeds (m,) in m/s, larger is better; NaN marks a failed evaluation."""

Selection = Literal["knn", "random", "all"]
"""Which of the 3N transformed candidates are evaluated: the N best predicted by the surrogate
(RevDEknn, the paper's method), N drawn at random (RevDE at the same budget, no surrogate), or all
3N (plain RevDE, three times the evaluations per generation)."""

SELECTIONS: Final[tuple[Selection, ...]] = ("knn", "random", "all")


@dataclass(frozen=True, slots=True)
class RevDEParams:
    """The learner's parameters; defaults are the paper's.

    ``population_size`` N; ``scaling_factor`` F; ``crossover_rate`` CR (probability of keeping a
    transformed coordinate); ``neighbours`` K of the surrogate; ``generations`` G, the initial
    population included; ``init_noise`` the standard deviation of the noise added to the inherited
    weights for rows 1..N−1 of the initial population; ``selection`` see :data:`Selection`.
    Invalid values raise ``ValueError`` naming the parameter.
    """

    population_size: int = DEFAULT_POPULATION_SIZE
    scaling_factor: float = DEFAULT_SCALING_FACTOR
    crossover_rate: float = DEFAULT_CROSSOVER_RATE
    neighbours: int = DEFAULT_NEIGHBOURS
    generations: int = DEFAULT_GENERATIONS
    init_noise: float = DEFAULT_INIT_NOISE
    selection: Selection = "knn"

    def __post_init__(self) -> None:
        def need(ok: bool, name: str, what: str) -> None:
            if not ok:
                raise ValueError(f"{name}: must be {what}, got {getattr(self, name)!r}")

        need(_is_int(self.population_size), "population_size", "an integer")
        need(self.population_size >= MIN_POPULATION_SIZE, "population_size", ">= 4")
        need(_is_real(self.scaling_factor), "scaling_factor", "a finite number")
        need(self.scaling_factor > 0, "scaling_factor", "> 0")
        need(_is_real(self.crossover_rate), "crossover_rate", "a finite number")
        need(0.0 <= self.crossover_rate <= 1.0, "crossover_rate", "in [0, 1]")
        need(_is_int(self.neighbours), "neighbours", "an integer")
        need(self.neighbours >= 1, "neighbours", ">= 1")
        need(_is_int(self.generations), "generations", "an integer")
        need(self.generations >= 1, "generations", ">= 1")
        need(_is_real(self.init_noise), "init_noise", "a finite number")
        need(self.init_noise >= 0, "init_noise", ">= 0")
        need(self.selection in SELECTIONS, "selection", f"one of {', '.join(SELECTIONS)}")

    @property
    def evaluations_per_generation(self) -> int:
        """Candidates evaluated in each generation after the first: N, or 3N for ``all``."""
        return 3 * self.population_size if self.selection == "all" else self.population_size

    @property
    def budget(self) -> int:
        """Total evaluations of one run: N + (G − 1)·N (or N + (G − 1)·3N for ``all``)."""
        return self.population_size + (self.generations - 1) * self.evaluations_per_generation


def _is_int(value: object) -> bool:
    return isinstance(value, int | np.integer) and not isinstance(value, bool)


def _is_real(value: object) -> bool:
    return (
        isinstance(value, int | float | np.integer | np.floating)
        and not isinstance(value, bool)
        and bool(np.isfinite(value))
    )


@dataclass(frozen=True)
class Trials:
    """Every evaluated candidate, in evaluation order.

    ``weights`` (m, d); ``speeds`` (m,) m/s as returned by the objective (NaN kept);
    ``predicted`` (m,) the surrogate's predicted speed, NaN for the initial population (and for
    candidates selected without the surrogate); ``generation`` (m,) 0 for the initial population.
    """

    weights: FloatArray
    speeds: FloatArray
    predicted: FloatArray
    generation: IntArray

    @staticmethod
    def empty(dimension: int) -> Trials:
        return Trials(
            np.empty((0, dimension)), np.empty(0), np.empty(0), np.empty(0, dtype=np.int64)
        )

    def __len__(self) -> int:
        return int(self.speeds.shape[0])

    def extended(
        self, weights: FloatArray, speeds: FloatArray, predicted: FloatArray, generation: int
    ) -> Trials:
        return Trials(
            np.concatenate([self.weights, weights]),
            np.concatenate([self.speeds, speeds]),
            np.concatenate([self.predicted, predicted]),
            np.concatenate([self.generation, np.full(len(speeds), generation, dtype=np.int64)]),
        )


@dataclass(frozen=True)
class RevDEState:
    """The learner between two generations.

    ``population`` (N, d) the best N candidates so far and ``scores`` (N,) their speeds with
    non-finite values replaced by −inf (the ranking value); ``trials`` everything evaluated so far
    (the surrogate's training set); ``generation`` the index of the last evaluated generation
    (−1 before the initial population is told).
    """

    inherited: FloatArray
    population: FloatArray
    scores: FloatArray
    trials: Trials
    generation: int = -1


@dataclass(frozen=True)
class Proposal:
    """Candidates to evaluate next: ``weights`` (m, d) and the surrogate's ``predicted`` (m,)."""

    weights: FloatArray
    predicted: FloatArray
    generation: int


@dataclass(frozen=True)
class Progress:
    """Reported to the progress callback after each evaluated generation (0-based)."""

    generation: int
    generations: int
    evaluations: int
    best_speed: float


@dataclass(frozen=True)
class RevDEResult:
    """The outcome of one learning run.

    ``best_weights`` (d,) the best candidate seen (the inherited weights if no speed was finite)
    and ``best_speed`` its speed (m/s); ``inherited_speed`` the speed of row 0, the inherited
    weights unchanged; ``trials`` every evaluation.
    """

    best_weights: FloatArray
    best_speed: float
    inherited_speed: float
    trials: Trials
    params: RevDEParams = field(default_factory=RevDEParams)

    @property
    def evaluations(self) -> int:
        return len(self.trials)


def ranking_scores(speeds: FloatArray) -> FloatArray:
    """Speeds as ranking values: non-finite speeds become −inf, the worst."""
    return np.where(np.isfinite(speeds), speeds, -np.inf)


def initial_population(
    inherited: FloatArray, rng: np.random.Generator, params: RevDEParams
) -> FloatArray:
    """(N, d): row 0 is ``inherited`` unchanged; rows 1..N−1 add N(0, init_noise²), clipped."""
    noise = rng.normal(0.0, params.init_noise, size=(params.population_size - 1, inherited.size))
    perturbed = np.clip(inherited[None, :] + noise, WEIGHT_LOW, WEIGHT_HIGH)
    return np.concatenate([inherited[None, :], perturbed])


def reversible_transform(
    x1: FloatArray, x2: FloatArray, x3: FloatArray, scaling_factor: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The RevDE update (each argument (N, d)): y1 = x1 + F(x2 − x3), y2 = x2 + F(x3 − y1),
    y3 = x3 + F(y1 − y2). Each line shears one block by the others, so the map is invertible for
    every F (see :func:`inverse_transform`)."""
    F = scaling_factor
    y1 = x1 + F * (x2 - x3)
    y2 = x2 + F * (x3 - y1)
    y3 = x3 + F * (y1 - y2)
    return y1, y2, y3


def inverse_transform(
    y1: FloatArray, y2: FloatArray, y3: FloatArray, scaling_factor: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The inverse of :func:`reversible_transform`, undoing its three shears in reverse order."""
    F = scaling_factor
    x3 = y3 - F * (y1 - y2)
    x2 = y2 - F * (x3 - y1)
    x1 = y1 - F * (x2 - x3)
    return x1, x2, x3


def transform_matrix(scaling_factor: float) -> FloatArray:
    """The 3×3 matrix R with [y1, y2, y3] = R · [x1, x2, x3], applied coordinate-wise."""
    columns = []
    for j in range(3):
        x1, x2, x3 = (np.full((1, 1), 1.0 if i == j else 0.0) for i in range(3))
        columns.append([float(y[0, 0]) for y in reversible_transform(x1, x2, x3, scaling_factor)])
    return np.array(columns).T


def transformed_candidates(
    population: FloatArray, rng: np.random.Generator, params: RevDEParams
) -> FloatArray:
    """(3N, d): the transform of the population and two independent permutations of it, uniform
    crossover with its parents (each coordinate of y_k kept with probability CR, else x_k's), then
    clipped to [-1, 1]. Rows are y1 then y2 then y3."""
    x1 = population
    x2 = population[rng.permutation(len(population))]
    x3 = population[rng.permutation(len(population))]
    parents = np.concatenate([x1, x2, x3])
    children = np.concatenate(reversible_transform(x1, x2, x3, params.scaling_factor))
    keep = rng.random(children.shape) < params.crossover_rate
    return np.clip(np.where(keep, children, parents), WEIGHT_LOW, WEIGHT_HIGH)


def surrogate_predictions(trials: Trials, candidates: FloatArray, neighbours: int) -> FloatArray:
    """(m,) the mean speed of each candidate's K nearest evaluated trials (Euclidean distance).

    The regressor is fitted on every trial so far. A non-finite speed is trained as the worst
    finite speed seen (0 if there is none), so that the surrogate steers away from failures
    without the infinities a regressor cannot average. K is capped at the number of trials.
    """
    finite = np.isfinite(trials.speeds)
    worst = float(trials.speeds[finite].min()) if finite.any() else 0.0
    targets = np.where(finite, trials.speeds, worst)
    model = KNeighborsRegressor(n_neighbors=min(neighbours, len(trials)))
    model.fit(trials.weights, targets)
    return np.asarray(model.predict(candidates), dtype=np.float64)


def init(
    inherited_weights: npt.ArrayLike, rng: np.random.Generator, params: RevDEParams
) -> tuple[RevDEState, Proposal]:
    """Validate the inherited weights (d,) and propose the initial population (N, d)."""
    inherited = np.asarray(inherited_weights, dtype=np.float64)
    if inherited.ndim != 1 or inherited.size == 0:
        raise ValueError(
            f"inherited_weights: must be a non-empty vector (d,), got shape {inherited.shape}"
        )
    if not np.all(np.isfinite(inherited)) or np.any(np.abs(inherited) > WEIGHT_HIGH):
        raise ValueError("inherited_weights: every weight must be finite and in [-1, 1]")
    population = initial_population(inherited, rng, params)
    state = RevDEState(
        inherited=inherited,
        population=population,
        scores=np.full(len(population), -np.inf),
        trials=Trials.empty(inherited.size),
    )
    return state, Proposal(population, np.full(len(population), np.nan), 0)


def ask(state: RevDEState, rng: np.random.Generator, params: RevDEParams) -> Proposal:
    """Propose the next generation: 3N transformed candidates, of which the surrogate's N best
    predicted (``knn``, ties to the earlier row), N at random (``random``) or all (``all``)."""
    if state.generation < 0:
        raise ValueError("state: the initial population has not been told its speeds yet")
    candidates = transformed_candidates(state.population, rng, params)
    generation = state.generation + 1
    n = params.population_size
    if params.selection == "knn":
        predicted = surrogate_predictions(state.trials, candidates, params.neighbours)
        chosen = np.argsort(-predicted, kind="stable")[:n]
        return Proposal(candidates[chosen], predicted[chosen], generation)
    if params.selection == "random":
        chosen = rng.choice(len(candidates), size=n, replace=False)
        return Proposal(candidates[chosen], np.full(n, np.nan), generation)
    return Proposal(candidates, np.full(len(candidates), np.nan), generation)


def tell(
    state: RevDEState, proposal: Proposal, speeds: npt.ArrayLike, params: RevDEParams
) -> RevDEState:
    """Record the speeds (m,) of a proposal's candidates; the new population is the best N of the
    old population and the new candidates (ties keep the older candidate). Telling the initial
    population (generation 0) sets the population to it as it is."""
    values = _checked_speeds(speeds, len(proposal.weights))
    trials = state.trials.extended(
        proposal.weights, values, proposal.predicted, proposal.generation
    )
    scores = ranking_scores(values)
    if proposal.generation == 0:
        return replace(
            state, population=proposal.weights, scores=scores, trials=trials, generation=0
        )
    pool = np.concatenate([state.population, proposal.weights])
    pool_scores = np.concatenate([state.scores, scores])
    keep = np.argsort(-pool_scores, kind="stable")[: params.population_size]
    return replace(
        state,
        population=pool[keep],
        scores=pool_scores[keep],
        trials=trials,
        generation=proposal.generation,
    )


def _checked_speeds(speeds: npt.ArrayLike, expected: int) -> FloatArray:
    values = np.asarray(speeds, dtype=np.float64)
    if values.shape != (expected,):
        raise ValueError(f"objective: must return {expected} speeds, got shape {values.shape}")
    return values


def best(state: RevDEState) -> tuple[FloatArray, float]:
    """The best trial so far (weights (d,), speed m/s); the inherited weights and NaN if no trial
    has a finite speed. The earliest trial wins a tie."""
    scores = ranking_scores(state.trials.speeds)
    if len(scores) == 0 or not np.isfinite(scores).any():
        return state.inherited.copy(), float("nan")
    index = int(np.argmax(scores))
    return state.trials.weights[index].copy(), float(state.trials.speeds[index])


def run(
    objective: Objective,
    inherited_weights: npt.ArrayLike,
    rng: np.random.Generator,
    params: RevDEParams | None = None,
    progress: Callable[[Progress], None] | None = None,
) -> RevDEResult:
    """Learn from ``inherited_weights`` (d,): G generations, one objective call each.

    Evaluates exactly ``params.budget`` candidates; ``progress`` is called after every generation.
    """
    params = params or RevDEParams()
    state, proposal = init(inherited_weights, rng, params)
    while True:
        state = tell(state, proposal, objective(proposal.weights), params)
        if progress is not None:
            progress(
                Progress(state.generation, params.generations, len(state.trials), best(state)[1])
            )
        if state.generation + 1 >= params.generations:
            break
        proposal = ask(state, rng, params)
    weights, speed = best(state)
    return RevDEResult(
        best_weights=weights,
        best_speed=speed,
        inherited_speed=float(state.trials.speeds[0]),
        trials=state.trials,
        params=params,
    )
