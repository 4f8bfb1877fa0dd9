"""The one entry point a dispatcher calls: run any robot job and return its result."""

from __future__ import annotations

from evogait.jobs import EvaluationJob, EvaluationResult, LearningJob, LearningResult
from evogait_worker.learning import run_evaluation_job, run_learning_job


def execute(
    job: LearningJob | EvaluationJob, threads: int = 1
) -> LearningResult | EvaluationResult:
    """Run ``job`` with ``threads`` MuJoCo threads (the result does not depend on them)."""
    if isinstance(job, LearningJob):
        return run_learning_job(job, threads)
    return run_evaluation_job(job, threads)
