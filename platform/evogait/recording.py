"""The coordinator's lineage over the real store: job results in, lineage records out."""

from __future__ import annotations

import json
import math

from evogait.core.body import develop
from evogait.core.descriptors import describe
from evogait.core.genome import genotype_to_json
from evogait.jobs import LearningResult
from evogait.lineage import (
    GenerationStats,
    LearningTrial,
    LineageStore,
    RobotRecord,
    RunStatus,
)
from evogait.run_state import GenerationSummary, JobResult, Outcome, PlannedRobot


def robot_record(
    run_id: int, robot: PlannedRobot, result: JobResult, max_modules: int
) -> tuple[RobotRecord, list[LearningTrial]]:
    """The lineage rows of one finished job (speeds in m/s).

    ``unstable`` is set when any of the robot's simulations went unstable (its speed then
    counted as 0, SPEC §4). A trial whose objective was not finite is stored as NaN.
    """
    body = develop(robot.genotype, max_modules)
    if isinstance(result, LearningResult):
        inherited_weights = tuple(result.inherited_weights)
        learned_weights: tuple[float, ...] | None = tuple(result.learned_weights)
        inherited_speed = result.inherited_speed_m_s
        learned_speed = result.learned_speed_m_s
        unstable = result.unstable_evaluations > 0
        trials = [
            LearningTrial(
                trial=index,
                generation=trial.generation,
                speed=math.nan if trial.speed_m_s is None else trial.speed_m_s,
                predicted_speed=trial.predicted_speed_m_s,
                weights=tuple(trial.weights),
            )
            for index, trial in enumerate(result.trials)
        ]
    else:
        inherited_weights = tuple(result.weights)
        learned_weights = None
        inherited_speed = result.speed_m_s
        learned_speed = None
        unstable = not result.stable
        trials = []
    record = RobotRecord(
        run_id=run_id,
        robot_id=robot.robot_id,
        born_generation=robot.generation,
        slot=robot.slot,
        parent1_id=robot.parent1_id,
        parent2_id=robot.parent2_id,
        genotype=genotype_to_json(robot.genotype),
        body=json.dumps(body.to_tree()),
        valid=result.valid,
        unstable=unstable,
        inherited_weights=inherited_weights,
        learned_weights=learned_weights,
        inherited_speed=inherited_speed,
        learned_speed=learned_speed,
        fitness=result.fitness_m_s,
        descriptors=describe(body),
        job_seconds=result.timings.wall_s,
    )
    return record, trials


class StoreLineage:
    """Implements :class:`evogait.coordinator.Lineage` over a :class:`LineageStore`."""

    def __init__(self, store: LineageStore, max_modules: dict[int, int]) -> None:
        self._store = store
        self._max_modules = max_modules  # per run id: the body limit its robots develop with

    def record_result(self, run_id: int, robot: PlannedRobot, result: JobResult) -> None:
        record, trials = robot_record(run_id, robot, result, self._max_modules[run_id])
        self._store.record_robot(record, trials)

    def recorded_outcomes(
        self, run_id: int, born_generation: int
    ) -> list[tuple[Outcome, float | None]]:
        return [
            (Outcome(r.robot_id, r.fitness, r.learned_weights), r.learning_delta)
            for r in self._store.robots_born(run_id, born_generation)
        ]

    def commit_generation(self, run_id: int, summary: GenerationSummary) -> None:
        self._store.commit_generation(
            run_id,
            summary.generation,
            population=[robot_id for robot_id, _ in summary.population],
            stats=GenerationStats(
                mean_fitness=summary.mean_fitness,
                max_fitness=summary.max_fitness,
                mean_learning_delta=summary.mean_learning_delta,
            ),
            checkpoint=summary.checkpoint,
        )

    def latest_checkpoint(self, run_id: int) -> str | None:
        checkpoint = self._store.latest_checkpoint(run_id)
        return None if checkpoint is None else checkpoint.state

    def mark_running(self, run_id: int) -> None:
        self._store.set_run_status(run_id, RunStatus.RUNNING)

    def mark_finished(self, run_id: int) -> None:
        self._store.set_run_status(run_id, RunStatus.FINISHED)

    def mark_failed(self, run_id: int, error: str) -> None:
        self._store.set_run_status(run_id, RunStatus.FAILED, error=error)
