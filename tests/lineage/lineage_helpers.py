"""Builders of realistic lineage records for the tests (real genotypes, bodies, descriptors)."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from evogait.core.body import develop
from evogait.core.descriptors import describe
from evogait.core.genome import genotype_to_json, random_genotype
from evogait.lineage import GenerationStats, LearningTrial, LineageStore, RobotRecord


def make_run(store: LineageStore, **overrides: Any) -> int:
    values: dict[str, Any] = {
        "name": "test run",
        "mode": "evolution+learning",
        "seed": 7,
        "config": json.dumps({"mu": 4, "lambda": 2}),
        "config_hash": "c0ffee",
    }
    values.update(overrides)
    return store.create_run(**values)


def make_robot(
    run_id: int,
    robot_id: int,
    *,
    born_generation: int = 0,
    slot: int | None = None,
    parents: tuple[int | None, int | None] = (None, None),
    learned: bool = True,
    seed: int | None = None,
    **overrides: Any,
) -> RobotRecord:
    """A robot with a real random genotype, its decoded body and descriptors."""
    rng = np.random.default_rng(robot_id if seed is None else seed)
    genotype = random_genotype(rng)
    body = develop(genotype)
    weights = tuple(float(w) for w in body.brain_weights().ravel())
    inherited = float(rng.uniform(0.0, 0.05))
    values: dict[str, Any] = {
        "run_id": run_id,
        "robot_id": robot_id,
        "born_generation": born_generation,
        "slot": robot_id if slot is None else slot,
        "parent1_id": parents[0],
        "parent2_id": parents[1],
        "genotype": genotype_to_json(genotype),
        "body": json.dumps(body.to_tree()),
        "valid": True,
        "unstable": False,
        "inherited_weights": weights,
        "learned_weights": tuple(w / 2 for w in weights) if learned else None,
        "inherited_speed": inherited,
        "learned_speed": inherited + 0.01 if learned else None,
        "fitness": inherited + 0.01 if learned else inherited,
        "descriptors": describe(body),
        "job_seconds": 1.5,
        "worker": "host:1",
    }
    values.update(overrides)
    return RobotRecord(**values)


def make_trials(count: int, weights: int, *, seed: int = 0) -> list[LearningTrial]:
    rng = np.random.default_rng(seed)
    return [
        LearningTrial(
            trial=i,
            generation=i // 25,
            speed=float(rng.uniform(0, 0.1)),
            predicted_speed=None if i < 25 else float(rng.uniform(0, 0.1)),
            weights=tuple(float(w) for w in rng.uniform(-1, 1, weights)),
        )
        for i in range(count)
    ]


def populate(store: LineageStore) -> int:
    """A run with 4 initial robots and 2 children (5 = 4×1 after 4 = 0×1), trials, 2 generations."""
    run_id = make_run(store, name="cli run")
    for robot_id in range(4):
        store.record_robot(make_robot(run_id, robot_id), make_trials(25, 3, seed=robot_id))
    store.record_robot(make_robot(run_id, 4, born_generation=1, slot=0, parents=(0, 1)))
    store.record_robot(
        make_robot(run_id, 5, born_generation=1, slot=1, parents=(4, 1), inherited_speed=math.nan),
        [LearningTrial(0, 0, math.nan, None, (0.1, 0.2, 0.3))],
    )
    stats = GenerationStats(0.02, 0.04, 0.01)
    store.commit_generation(run_id, 0, population=[0, 1, 2, 3], stats=stats, checkpoint="{}")
    store.commit_generation(run_id, 1, population=[5, 4, 1, 0], stats=stats, checkpoint="{}")
    return run_id
