"""The run state machine: bookkeeping, arrival-order independence and checkpoint replay."""

from __future__ import annotations

import json

import numpy as np
import pytest

from evogait.core.body import develop
from evogait.jobs import EvaluationJob, LearningJob
from evogait.run_state import PlannedRobot, RunState, decode_checkpoint
from support.fakes import config, fake_result

Lineage = list[tuple[int, int, str, int | None, int | None, float | None]]


def run(
    state: RunState, order_rng: np.random.Generator | None = None, stop_after: int | None = None
) -> tuple[Lineage, list[list[tuple[int, int]]], list[str]]:
    """Drive a run to its end (or ``stop_after`` generations); returns lineage and populations."""
    lineage: Lineage = []
    populations: list[list[tuple[int, int]]] = []
    checkpoints: list[str] = []
    closed = 0
    while not state.finished and (stop_after is None or closed < stop_after):
        robots: list[PlannedRobot] = state.plan()
        results = [(r, fake_result(state.job(r))) for r in robots]
        if order_rng is not None:
            order_rng.shuffle(results)  # type: ignore[arg-type]
        for robot, result in results:
            assert state.accept(robot.robot_id, result)
            assert not state.accept(robot.robot_id, result), "a duplicate must be a no-op"
            lineage.append(
                (
                    robot.robot_id,
                    robot.generation,
                    json.dumps(state.job(robot).genotype),
                    robot.parent1_id,
                    robot.parent2_id,
                    result.fitness_m_s,
                )
            )
        summary = state.close_generation()
        populations.append(summary.population)
        checkpoints.append(summary.checkpoint)
        closed += 1
    return sorted(lineage), populations, checkpoints


@pytest.mark.parametrize("mode", ["evolution", "evolution+learning", "lamarckian"])
def test_bookkeeping_of_a_run(mode: str) -> None:
    cfg = config(mode)
    lineage, populations, _ = run(RunState(1, cfg))
    assert [row[0] for row in lineage] == list(range(8 + 4 * 4))
    assert all(len(p) == 8 for p in populations) and len(populations) == 5
    born = {row[0]: row[1] for row in lineage}
    for _, generation, _, p1, p2, _ in lineage:
        if generation == 0:
            assert p1 is None and p2 is None
        else:
            assert p1 != p2
            assert born[p1] < generation and born[p2] < generation  # type: ignore[index]
    for g, population in enumerate(populations):
        assert all(born[rid] <= g for rid, _ in population)
        assert [rank for _, rank in population] == list(range(8))


def test_arrival_order_does_not_change_the_lineage() -> None:
    in_order = run(RunState(1, config()))
    shuffled = run(RunState(1, config()), order_rng=np.random.default_rng(3))
    assert in_order[0] == shuffled[0] and in_order[1] == shuffled[1]


@pytest.mark.parametrize("mode", ["evolution", "lamarckian"])
def test_resuming_from_any_checkpoint_replays_the_same_run(mode: str) -> None:
    full_lineage, full_populations, checkpoints = run(RunState(1, config(mode)))
    for stopped_after in range(1, len(checkpoints)):
        resumed = RunState(1, config(mode))
        resumed.restore(checkpoints[stopped_after - 1])
        tail_lineage, tail_populations, _ = run(resumed)
        assert tail_populations == full_populations[stopped_after:]
        assert tail_lineage == [row for row in full_lineage if row[1] >= stopped_after]


def test_lamarckian_children_inherit_learned_weights() -> None:
    state = RunState(1, config("lamarckian", generations=1))
    robots = state.plan()
    for robot in robots:
        state.accept(robot.robot_id, fake_result(state.job(robot)))
    state.close_generation()
    for ind in state.population:
        planned = next(r for r in robots if r.robot_id == ind.robot_id)
        body = develop(planned.genotype)
        if body.num_hinges:
            assert ind.breeding != planned.genotype
            first = body.hinge_indices[0]
            assert develop(ind.breeding).modules[first].weights == tuple(
                min(1.0, w + 0.01) for w in body.brain_weights()[0]
            )


def test_learning_jobs_carry_the_learner_and_a_per_slot_seed() -> None:
    state = RunState(5, config("evolution+learning"))
    robots = state.plan()
    jobs = [state.job(r) for r in robots]
    assert all(isinstance(j, LearningJob) for j in jobs)
    seeds = {tuple(j.seed) for j in jobs if isinstance(j, LearningJob) and isinstance(j.seed, list)}
    assert len(seeds) == len(robots)
    assert isinstance(RunState(5, config()).job(robots[0]), EvaluationJob)


def test_checkpoint_round_trip() -> None:
    state = RunState(1, config())
    _, _, checkpoints = run(state, stop_after=2)
    generation, population, _ = decode_checkpoint(checkpoints[-1])
    assert generation == 1
    assert [ind.robot_id for ind in population] == [ind.robot_id for ind in state.population]
