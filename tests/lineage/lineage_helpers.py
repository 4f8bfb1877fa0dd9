"""Builders of realistic lineage records for the tests (real genotypes, bodies, descriptors)."""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from evogait.core.body import develop
from evogait.core.descriptors import describe
from evogait.core.genome import genotype_to_json, random_genotype
from evogait.lineage import LearningTrial, LineageStore, RobotRecord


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
