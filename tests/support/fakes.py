"""Deterministic stand-ins for worker results, for coordinator and run-state tests."""

from __future__ import annotations

import hashlib
import json

from evogait.config import EvolutionConfig, RunConfig
from evogait.jobs import EvaluationJob, EvaluationResult, LearningJob, LearningResult, Timings

TIMINGS = Timings(wall_s=0.0, simulation_wall_s=0.0, simulated_s=0.0)


def fake_speed(genotype_json: str) -> float:
    """A deterministic stand-in for the physics: a hash of the genotype in [0, 0.1) m/s."""
    digest = hashlib.sha256(genotype_json.encode()).digest()
    return int.from_bytes(digest[:4], "big") / 2**32 / 10


def fake_result(job: EvaluationJob | LearningJob) -> EvaluationResult | LearningResult:
    speed = fake_speed(json.dumps(job.genotype, sort_keys=True))
    weights = job.start_weights()
    hinges = len(weights) // 3
    if isinstance(job, EvaluationJob):
        return EvaluationResult(
            job_id=job.job_id,
            valid=True,
            hinges=hinges,
            evaluations=1,
            unstable_evaluations=0,
            timings=TIMINGS,
            weights=weights,
            speed_m_s=speed,
            stable=True,
        )
    learned = [min(1.0, w + 0.01) for w in weights]
    return LearningResult(
        job_id=job.job_id,
        valid=True,
        hinges=hinges,
        evaluations=0,
        unstable_evaluations=0,
        timings=TIMINGS,
        inherited_weights=weights,
        learned_weights=learned,
        inherited_speed_m_s=speed,
        learned_speed_m_s=speed * 1.5,
        learning_delta_m_s=speed * 0.5,
        trials=[],
    )


def config(mode: str = "evolution", generations: int = 4) -> RunConfig:
    return RunConfig(
        mode=mode,  # type: ignore[arg-type]
        seed=42,
        evolution=EvolutionConfig(population_size=8, offspring_size=4, generations=generations),
    )
