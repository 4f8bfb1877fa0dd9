"""The learning and evaluation jobs over the real MuJoCo engine, on short simulations."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from evogait.jobs import EvaluationJob, LearnerConfig, LearningJob, LearningResult
from evogait.simulation import SimulationSettings
from evogait_worker.engine import Engine
from evogait_worker.learning import run_evaluation_job, run_learning_job

BODIES = Path(__file__).resolve().parents[2] / "platform" / "evogait" / "reference_bodies"
SHORT = SimulationSettings(time_s=3.0)
SMALL = LearnerConfig(population_size=8, generations=4)
W = [0.5, -0.5, 0.8]


def reference(name: str) -> dict[str, Any]:
    document: dict[str, Any] = json.loads((BODIES / f"{name}.json").read_text(encoding="utf-8"))
    return document


def grammar(core_rule: list[Any], brick_rule: list[Any]) -> dict[str, Any]:
    return {
        "format": "evogait-lsystem/1",
        "rules": {"C": core_rule, "B": brick_rule, "AJ1": [{"AJ1": W}], "AJ2": [{"AJ2": W}]},
    }


# Core, a bar of bricks in front: nothing to learn.
HINGELESS = grammar(["C", "addf", "B"], ["B", "addf", "B"])
# Three hinges, and a brick chain that curls back into the core's side: overlaps itself at rest.
OVERLAPPING = grammar(
    ["C", "addf", {"AJ1": W}, "moveb", "addr", "B", "mover"], ["addr", "B", "movel"]
)


@pytest.fixture(scope="module")
def spider_result() -> LearningResult:
    job = LearningJob(
        job_id="spider", genotype=reference("spider"), settings=SHORT, learner=SMALL, seed=[3, 0, 1]
    )
    return run_learning_job(job, threads=2)


def test_learning_raises_speed_over_the_inherited_brain(spider_result: LearningResult) -> None:
    result = spider_result
    assert result.valid and result.hinges == 8
    assert result.inherited_speed_m_s is not None and result.learned_speed_m_s is not None
    assert result.learning_delta_m_s == result.learned_speed_m_s - result.inherited_speed_m_s
    assert result.learning_delta_m_s > 0.0
    # More than a rounding gain: the learned gait is at least twice as fast on this body.
    assert result.learned_speed_m_s > 2.0 * result.inherited_speed_m_s


def test_trials_are_the_whole_budget_from_the_inherited_brain(
    spider_result: LearningResult,
) -> None:
    result = spider_result
    assert result.evaluations == len(result.trials) == SMALL.budget == 8 + 3 * 8
    first = result.trials[0]
    assert first.weights == result.inherited_weights
    assert first.speed_m_s == result.inherited_speed_m_s and first.predicted_speed_m_s is None
    assert [t.generation for t in result.trials] == [g for g in range(4) for _ in range(8)]
    assert all(t.predicted_speed_m_s is not None for t in result.trials[8:])
    best = max(result.trials, key=lambda t: t.speed_m_s or 0.0)
    assert best.weights == result.learned_weights and best.speed_m_s == result.learned_speed_m_s
    assert result.timings.simulated_s == pytest.approx(32 * 3.0)
    assert 0.0 < result.timings.simulation_wall_s <= result.timings.wall_s


def test_the_learned_brain_evaluates_to_the_learned_speed(spider_result: LearningResult) -> None:
    again = run_evaluation_job(
        EvaluationJob(
            genotype=reference("spider"),
            settings=SHORT,
            inherited_weights=spider_result.learned_weights,
        )
    )
    assert again.valid and again.evaluations == 1
    assert again.speed_m_s == spider_result.learned_speed_m_s


def test_the_result_round_trips_through_json(spider_result: LearningResult) -> None:
    text = spider_result.model_dump_json()
    assert LearningResult.model_validate_json(text) == spider_result
    assert json.loads(text)["job_id"] == "spider"


def test_same_seed_same_trials_whatever_the_threads(spider_result: LearningResult) -> None:
    job = LearningJob(
        job_id="spider", genotype=reference("spider"), settings=SHORT, learner=SMALL, seed=[3, 0, 1]
    )
    again = run_learning_job(job, threads=1)
    assert again.trials == spider_result.trials
    other = run_learning_job(job.model_copy(update={"seed": [3, 0, 2]}), threads=2)
    assert other.trials[0] == spider_result.trials[0]  # the same inherited brain
    assert other.trials[1:] != spider_result.trials[1:]


def test_progress_is_reported_per_generation() -> None:
    reports: list[int] = []
    job = LearningJob(
        genotype=reference("snake"),
        settings=SimulationSettings(time_s=0.5),
        learner=LearnerConfig(population_size=4, generations=3),
        seed=0,
    )
    run_learning_job(job, progress=lambda p: reports.append(p.evaluations))
    assert reports == [4, 8, 12]


def test_a_body_without_hinges_gets_no_trials() -> None:
    job = LearningJob(genotype=HINGELESS, settings=SHORT, learner=SMALL, seed=0)
    assert job.body().num_hinges == 0
    result = run_learning_job(job)
    assert result.valid and result.hinges == 0
    assert result.trials == [] and result.inherited_weights == [] == result.learned_weights
    assert result.evaluations == 1  # the inherited speed is still measured
    assert result.learned_speed_m_s == result.inherited_speed_m_s is not None
    assert result.learning_delta_m_s == 0.0
    assert LearningResult.model_validate_json(result.model_dump_json()) == result


def test_an_invalid_body_gets_no_fitness_and_no_trials() -> None:
    job = LearningJob(genotype=OVERLAPPING, settings=SHORT, learner=SMALL, seed=0)
    assert job.body().num_hinges == 3
    assert not Engine(job.body(), SHORT).valid  # the precondition: it overlaps itself at rest
    result = run_learning_job(job)
    assert not result.valid and result.hinges == 3
    assert result.trials == [] and result.evaluations == 0
    assert result.inherited_speed_m_s is None and result.learned_speed_m_s is None
    assert result.learning_delta_m_s is None
    evaluation = run_evaluation_job(EvaluationJob(genotype=OVERLAPPING, settings=SHORT))
    assert not evaluation.valid and evaluation.speed_m_s is None and evaluation.evaluations == 0


def test_evaluation_job_is_one_evaluation_of_the_inherited_brain(
    spider_result: LearningResult,
) -> None:
    result = run_evaluation_job(
        EvaluationJob(job_id="e", genotype=reference("spider"), settings=SHORT), threads=2
    )
    assert result.valid and result.stable and result.evaluations == 1
    assert result.weights == spider_result.inherited_weights
    assert result.speed_m_s == spider_result.inherited_speed_m_s
    assert result.timings.simulated_s == pytest.approx(3.0)
    assert np.isfinite(result.timings.wall_s)


@pytest.mark.slow
def test_paper_settings_learn_on_every_reference_body() -> None:
    """The paper's learner and 30 s evaluations: 250 trials per body, every delta positive."""
    for name in ("snake", "spider", "gecko"):
        job = LearningJob(genotype=reference(name), seed=0)
        result = run_learning_job(job, threads=2)
        assert result.evaluations == len(result.trials) == 250
        assert result.learning_delta_m_s is not None and result.learning_delta_m_s > 0.0
