"""Benchmark the lineage store on a synthetic paper-scale run (SPEC §9: writes ≤ 5 % of a run).

Writes what a paper-scale Evolution + Learning run writes — μ + λ·G robots (800), each with its
learning trials (250 × 30 weights: 200,000 trials), and G + 1 generations with their populations
and checkpoints — through :class:`evogait.lineage.LineageStore`, one transaction per robot and
per generation exactly as the coordinator does, then reports the write time, its share of a
3-hour run, and the database size, on SQLite and/or PostgreSQL.

    .venv/bin/python scripts/bench_lineage.py                  # both backends, paper scale
    .venv/bin/python scripts/bench_lineage.py --backend sqlite --smoke   # a few seconds (CI)

The records are built before the clock starts (the coordinator builds them from job results);
the timed part is the store's encoding and the database's work. PostgreSQL runs in a throw-away
schema of the server at ``--postgres-url`` (dropped afterwards).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
import uuid
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "platform"))

from sqlalchemy import create_engine, text
from sqlalchemy.engine import make_url

from evogait.core.body import develop
from evogait.core.descriptors import describe
from evogait.core.genome import genotype_to_json, random_genotype
from evogait.lineage import (
    GenerationStats,
    LearningTrial,
    LineageStore,
    RobotRecord,
    RunStatus,
)
from evogait.lineage.models import Base

RUN_HOURS = 3.0  # the paper-scale run the writes are compared with (SPEC §9)


@dataclass(frozen=True)
class Scale:
    mu: int
    lam: int
    generations: int
    trials: int
    weights: int

    @property
    def robots(self) -> int:
        return self.mu + self.lam * self.generations


@dataclass
class Result:
    backend: str
    robots: int
    trials: int
    weights: int
    generations: int
    write_s: float
    robot_ms_mean: float
    robot_ms_max: float
    generation_ms_mean: float
    resume_read_ms: float
    share_of_run_pct: float
    size_mb: float


def build_robots(
    run_id: int, scale: Scale, seed: int
) -> list[tuple[RobotRecord, list[LearningTrial]]]:
    """Realistic records: real random genotypes and bodies, uniform speeds and weights."""
    rng = np.random.default_rng(seed)
    robots = []
    for robot_id in range(scale.robots):
        generation = 0 if robot_id < scale.mu else 1 + (robot_id - scale.mu) // scale.lam
        slot = robot_id if generation == 0 else (robot_id - scale.mu) % scale.lam
        parents: tuple[int | None, int | None] = (None, None)
        if generation > 0:
            # Any two robots of earlier generations will do for the write cost.
            earlier = scale.mu + scale.lam * (generation - 1)
            first, second = rng.choice(earlier, size=2, replace=False)
            parents = (int(first), int(second))
        genotype = random_genotype(rng)
        body = develop(genotype)
        inherited = tuple(float(w) for w in rng.uniform(-1, 1, scale.weights))
        learned = tuple(float(w) for w in rng.uniform(-1, 1, scale.weights))
        inherited_speed, learned_speed = (float(v) for v in rng.uniform(0, 0.1, 2))
        trials = [
            LearningTrial(
                trial=t,
                generation=t // 25,
                speed=float(rng.uniform(0, 0.1)),
                predicted_speed=None if t < 25 else float(rng.uniform(0, 0.1)),
                weights=tuple(float(w) for w in rng.uniform(-1, 1, scale.weights)),
            )
            for t in range(scale.trials)
        ]
        record = RobotRecord(
            run_id=run_id,
            robot_id=robot_id,
            born_generation=generation,
            slot=slot,
            parent1_id=parents[0],
            parent2_id=parents[1],
            genotype=genotype_to_json(genotype),
            body=json.dumps(body.to_tree()),
            valid=True,
            unstable=False,
            inherited_weights=inherited,
            learned_weights=learned,
            inherited_speed=inherited_speed,
            learned_speed=learned_speed,
            fitness=learned_speed,
            descriptors=describe(body),
            job_seconds=float(rng.uniform(20, 60)),
            worker="bench:1",
        )
        robots.append((record, trials))
    return robots


def checkpoint_text(generation: int, population: list[int], rng: np.random.Generator) -> str:
    """About the size of the coordinator's checkpoint: population, fitness, RNG state."""
    state = np.random.default_rng(int(rng.integers(2**32))).bit_generator.state
    return json.dumps(
        {
            "generation": generation,
            "population": population,
            "fitness": [float(x) for x in rng.uniform(0, 0.1, len(population))],
            "rng": state,
        }
    )


def database_size_mb(store: LineageStore, sqlite_path: Path | None) -> float:
    if sqlite_path is not None:
        with store.engine.connect() as connection:
            # Fold the WAL into the main file so that the file size is the whole database.
            connection.exec_driver_sql("PRAGMA wal_checkpoint(TRUNCATE)")
        files = [sqlite_path, Path(f"{sqlite_path}-wal")]
        return sum(f.stat().st_size for f in files if f.exists()) / 1e6
    with store.engine.connect() as connection:
        total = sum(
            connection.execute(
                text("SELECT pg_total_relation_size(CAST(:t AS regclass))"), {"t": table}
            ).scalar_one()
            for table in Base.metadata.tables
        )
    return float(total) / 1e6


def run_benchmark(backend: str, url: str, scale: Scale, sqlite_path: Path | None) -> Result:
    with LineageStore.open(url) as store:
        run_id = store.create_run(
            name="bench",
            mode="evolution+learning",
            seed=1,
            config="{}",
            config_hash="bench",
            status=RunStatus.RUNNING,
        )
        robots = build_robots(run_id, scale, seed=1)
        rng = np.random.default_rng(2)
        stats = GenerationStats(mean_fitness=0.05, max_fitness=0.09, mean_learning_delta=0.01)
        robot_times: list[float] = []
        generation_times: list[float] = []
        started = time.perf_counter()
        cursor = 0
        for generation in range(scale.generations + 1):
            born = scale.mu if generation == 0 else scale.lam
            for record, trials in robots[cursor : cursor + born]:
                tick = time.perf_counter()
                store.record_robot(record, trials)
                robot_times.append(time.perf_counter() - tick)
            cursor += born
            population = [int(i) for i in rng.choice(cursor, size=scale.mu, replace=False)]
            checkpoint = checkpoint_text(generation, population, rng)
            tick = time.perf_counter()
            store.commit_generation(
                run_id, generation, population=population, stats=stats, checkpoint=checkpoint
            )
            generation_times.append(time.perf_counter() - tick)
        write_s = time.perf_counter() - started
        store.set_run_status(run_id, RunStatus.FINISHED)
        # What a resume reads: the last checkpoint and the robots of the generation after it.
        tick = time.perf_counter()
        store.latest_checkpoint(run_id)
        store.robots_born(run_id, scale.generations)
        resume_read_ms = (time.perf_counter() - tick) * 1e3
        size_mb = database_size_mb(store, sqlite_path)
    return Result(
        backend=backend,
        robots=scale.robots,
        trials=scale.robots * scale.trials,
        weights=scale.weights,
        generations=scale.generations,
        write_s=write_s,
        robot_ms_mean=1e3 * sum(robot_times) / len(robot_times),
        robot_ms_max=1e3 * max(robot_times),
        generation_ms_mean=1e3 * sum(generation_times) / len(generation_times),
        resume_read_ms=resume_read_ms,
        share_of_run_pct=100 * write_s / (RUN_HOURS * 3600),
        size_mb=size_mb,
    )


def bench_sqlite(scale: Scale) -> Result:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "bench.db"
        return run_benchmark("sqlite", f"sqlite:///{path}", scale, path)


def bench_postgresql(scale: Scale, server: str) -> Result:
    base = make_url(server)
    schema = f"evogait_bench_{uuid.uuid4().hex[:8]}"
    admin = create_engine(base)
    with admin.begin() as connection:
        connection.execute(text(f'CREATE SCHEMA "{schema}"'))
    try:
        url = base.update_query_dict({"options": f"-csearch_path={schema}"})
        return run_benchmark("postgresql", url.render_as_string(hide_password=False), scale, None)
    finally:
        with admin.begin() as connection:
            connection.execute(text(f'DROP SCHEMA "{schema}" CASCADE'))
        admin.dispose()


def markdown(results: list[Result]) -> str:
    lines = [
        "| backend | robots | trials × weights | write time | per robot (mean / max) "
        "| per generation | share of 3 h | database size | resume read |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        lines.append(
            f"| {r.backend} | {r.robots} | {r.trials:,} × {r.weights} | {r.write_s:.1f} s "
            f"| {r.robot_ms_mean:.1f} / {r.robot_ms_max:.1f} ms | {r.generation_ms_mean:.1f} ms "
            f"| {r.share_of_run_pct:.3f} % | {r.size_mb:.1f} MB | {r.resume_read_ms:.1f} ms |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backend", choices=["sqlite", "postgresql", "both"], default="both")
    parser.add_argument(
        "--postgres-url",
        default=os.environ.get(
            "EVOGAIT_TEST_POSTGRES_URL", "postgresql+psycopg://postgres@127.0.0.1:5432/test"
        ),
    )
    parser.add_argument("--mu", type=int, default=50)
    parser.add_argument("--lam", type=int, default=25)
    parser.add_argument("--generations", type=int, default=30)
    parser.add_argument("--trials", type=int, default=250, help="learning trials per robot")
    parser.add_argument("--weights", type=int, default=30, help="CPG weights per controller")
    parser.add_argument("--smoke", action="store_true", help="a tiny run (seconds), for CI")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    args = parser.parse_args(argv)
    scale = (
        Scale(mu=4, lam=2, generations=2, trials=10, weights=6)
        if args.smoke
        else Scale(args.mu, args.lam, args.generations, args.trials, args.weights)
    )
    results: list[Result] = []
    if args.backend in ("sqlite", "both"):
        results.append(bench_sqlite(scale))
    if args.backend in ("postgresql", "both"):
        results.append(bench_postgresql(scale, args.postgres_url))
    if args.json:
        print(json.dumps([asdict(r) for r in results], indent=2))
    else:
        print(markdown(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
