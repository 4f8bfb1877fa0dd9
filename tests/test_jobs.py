"""The job/result contract: fields named in errors, learner defaults, exact JSON round trip."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from pydantic import ValidationError

from evogait.core.genome import genotype_to_dict, random_genotype
from evogait.core.revdeknn import RevDEParams
from evogait.jobs import (
    EvaluationJob,
    EvaluationResult,
    LearnerConfig,
    LearningJob,
    LearningResult,
    Timings,
    Trial,
)
from evogait.simulation import SimulationSettings


def genotype(seed: int = 1) -> dict[str, Any]:
    return genotype_to_dict(random_genotype(np.random.default_rng(seed)))


def test_learner_defaults_are_the_papers() -> None:
    config = LearnerConfig()
    assert config.to_params() == RevDEParams()
    assert (config.population_size, config.scaling_factor, config.crossover_rate) == (25, 0.5, 0.9)
    assert (config.neighbours, config.generations, config.init_noise) == (3, 10, 0.5)
    assert config.budget == 250


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("population_size", 3),
        ("scaling_factor", 0.0),
        ("scaling_factor", float("inf")),
        ("crossover_rate", 1.01),
        ("crossover_rate", -0.01),
        ("neighbours", 0),
        ("generations", 0),
        ("init_noise", -1.0),
        ("selection", "greedy"),
        ("unknown", 1),
    ],
)
def test_invalid_learner_config_names_the_field(field: str, value: object) -> None:
    with pytest.raises(ValidationError) as caught:
        LearnerConfig.model_validate({field: value})
    assert caught.value.errors()[0]["loc"] == (field,)


def test_learning_job_defaults_to_the_genotypes_brain() -> None:
    job = LearningJob(genotype=genotype(), seed=[7, 0, 3])
    body = job.body()
    assert job.start_weights() == body.brain_weights().reshape(-1).tolist()
    assert job.settings == SimulationSettings()
    first = job.rng().random(3)
    np.testing.assert_array_equal(first, job.rng().random(3))
    assert not np.array_equal(
        first, LearningJob(genotype=genotype(), seed=[7, 0, 4]).rng().random(3)
    )


def test_jobs_reject_bad_input_naming_the_field() -> None:
    with pytest.raises(ValidationError, match="inherited_weights: the body has"):
        LearningJob(genotype=genotype(), seed=1, inherited_weights=[0.0])
    n = LearningJob(genotype=genotype(), seed=1).body().num_hinges
    with pytest.raises(ValidationError) as caught:
        LearningJob(genotype=genotype(), seed=1, inherited_weights=[2.0] * (3 * n))
    assert caught.value.errors()[0]["loc"][0] == "inherited_weights"
    with pytest.raises(ValidationError, match="format"):
        EvaluationJob(genotype={"format": "other", "rules": {}})
    with pytest.raises(ValidationError) as caught:
        LearningJob(genotype=genotype(), seed=-1)
    assert caught.value.errors()[0]["loc"][0] == "seed"


def test_jobs_and_results_round_trip_through_json() -> None:
    job = LearningJob(
        job_id="run-1/robot-7",
        genotype=genotype(3),
        seed=[1, 2, 3],
        settings=SimulationSettings(time_s=2.0),
        learner=LearnerConfig(generations=3, selection="random"),
    )
    assert LearningJob.model_validate_json(job.model_dump_json()) == job
    timings = Timings(wall_s=1.5, simulation_wall_s=1.25, simulated_s=150.0)
    result = LearningResult(
        job_id=job.job_id,
        valid=True,
        hinges=1,
        evaluations=2,
        unstable_evaluations=1,
        timings=timings,
        inherited_weights=[0.1, 0.2, 0.3],
        learned_weights=[0.1, -0.2, 0.3],
        inherited_speed_m_s=0.01,
        learned_speed_m_s=0.02,
        learning_delta_m_s=0.01,
        trials=[
            Trial(generation=0, weights=[0.1, 0.2, 0.3], speed_m_s=0.01, predicted_speed_m_s=None),
            Trial(
                generation=1,
                weights=[1 / 3, -0.2, 0.3],
                speed_m_s=0.0,
                predicted_speed_m_s=0.005,
                stable=False,
            ),
        ],
    )
    assert LearningResult.model_validate_json(result.model_dump_json()) == result
    evaluation = EvaluationResult(
        valid=False,
        hinges=0,
        evaluations=0,
        unstable_evaluations=0,
        timings=timings,
        weights=[],
        speed_m_s=None,
        stable=True,
    )
    assert EvaluationResult.model_validate_json(evaluation.model_dump_json()) == evaluation
