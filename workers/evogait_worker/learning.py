"""The robot jobs of the worker: lifetime learning (RevDEknn) and a single evaluation (SPEC §5, §8).

A job is self-contained (:mod:`evogait.jobs`): the worker develops the genotype, builds the MuJoCo
model of the body ONCE, and evaluates every RevDE generation as one batch through the engine
(C threads, off the GIL). The learner itself is the pure :mod:`evogait.core.revdeknn`; this module
only injects the engine as its objective and turns its outcome into a result.

- An invalid body (overlapping itself at rest) is never simulated: no fitness, no trials.
- A body without hinges has nothing to learn: one evaluation of the (empty) brain gives the
  inherited speed, which is also its learned speed; no trials.
- An unstable simulation is a result, not an error: speed 0 and ``stable=False`` (SPEC §4).

The worker never touches the database or the CLI: it returns results.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from evogait.core import revdeknn
from evogait.core.revdeknn import FloatArray, Progress
from evogait.jobs import (
    EvaluationJob,
    EvaluationResult,
    LearningJob,
    LearningResult,
    Timings,
    Trial,
    finite_or_none,
)
from evogait_worker.engine import Engine


@dataclass
class _MeteredObjective:
    """The engine as the learner's objective, remembering stability and time per evaluation."""

    engine: Engine
    stable: list[bool] = field(default_factory=list)
    wall_s: float = 0.0
    simulated_s: float = 0.0

    def __call__(self, weights: FloatArray) -> FloatArray:
        started = time.perf_counter()
        evaluation = self.engine.evaluate(weights)
        self.wall_s += time.perf_counter() - started
        self.simulated_s += evaluation.simulated_s * len(evaluation.speeds)
        self.stable.extend(bool(ok) for ok in evaluation.stable)
        return evaluation.speeds

    @property
    def evaluations(self) -> int:
        return len(self.stable)

    @property
    def unstable(self) -> int:
        return self.stable.count(False)

    def timings(self, started: float) -> Timings:
        return Timings(
            wall_s=time.perf_counter() - started,
            simulation_wall_s=self.wall_s,
            simulated_s=self.simulated_s,
        )


def run_learning_job(
    job: LearningJob,
    threads: int = 1,
    progress: Callable[[Progress], None] | None = None,
) -> LearningResult:
    """Run RevDEknn on one robot from its inherited brain; every trial is in the result.

    ``threads`` are the engine's simulation threads (results do not depend on them);
    ``progress`` is called after each RevDE generation.
    """
    started = time.perf_counter()
    body = job.body()
    inherited = job.start_weights()
    engine = Engine(body, job.settings, threads)
    objective = _MeteredObjective(engine)
    common = {"job_id": job.job_id, "hinges": engine.n_hinges, "inherited_weights": inherited}
    if not engine.valid:
        return LearningResult(
            **common,
            valid=False,
            evaluations=0,
            unstable_evaluations=0,
            learned_weights=inherited,
            inherited_speed_m_s=None,
            learned_speed_m_s=None,
            learning_delta_m_s=None,
            trials=[],
            timings=objective.timings(started),
        )
    if engine.n_hinges == 0:
        speed = finite_or_none(float(objective(np.zeros((1, 0)))[0]))
        return LearningResult(
            **common,
            valid=True,
            evaluations=objective.evaluations,
            unstable_evaluations=objective.unstable,
            learned_weights=inherited,
            inherited_speed_m_s=speed,
            learned_speed_m_s=speed,
            learning_delta_m_s=0.0 if speed is not None else None,
            trials=[],
            timings=objective.timings(started),
        )
    outcome = revdeknn.run(
        objective, np.asarray(inherited), job.rng(), job.learner.to_params(), progress
    )
    trials = outcome.trials
    inherited_speed = finite_or_none(outcome.inherited_speed)
    learned_speed = finite_or_none(outcome.best_speed)
    delta = (
        learned_speed - inherited_speed
        if learned_speed is not None and inherited_speed is not None
        else None
    )
    return LearningResult(
        **common,
        valid=True,
        evaluations=outcome.evaluations,
        unstable_evaluations=objective.unstable,
        learned_weights=outcome.best_weights.tolist(),
        inherited_speed_m_s=inherited_speed,
        learned_speed_m_s=learned_speed,
        learning_delta_m_s=delta,
        trials=[
            Trial(
                generation=int(trials.generation[i]),
                weights=trials.weights[i].tolist(),
                speed_m_s=finite_or_none(float(trials.speeds[i])),
                predicted_speed_m_s=finite_or_none(float(trials.predicted[i])),
                stable=objective.stable[i],
            )
            for i in range(len(trials))
        ],
        timings=objective.timings(started),
    )


def run_evaluation_job(job: EvaluationJob, threads: int = 1) -> EvaluationResult:
    """Evolution Only: one evaluation of the inherited brain (none for an invalid body)."""
    started = time.perf_counter()
    weights = job.start_weights()
    engine = Engine(job.body(), job.settings, threads)
    objective = _MeteredObjective(engine)
    speed: float | None = None
    stable = True
    if engine.valid:
        speed = finite_or_none(float(objective(np.asarray(weights).reshape(1, -1))[0]))
        stable = objective.stable[0]
    return EvaluationResult(
        job_id=job.job_id,
        valid=engine.valid,
        hinges=engine.n_hinges,
        evaluations=objective.evaluations,
        unstable_evaluations=objective.unstable,
        weights=weights,
        speed_m_s=speed,
        stable=stable,
        timings=objective.timings(started),
    )
