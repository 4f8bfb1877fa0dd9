"""Measure paper-preset Evolution + Learning generations on this machine (issue 6, SPEC §9).

Runs ``evogait run`` on the paper's parameters (μ = 50, λ = 25, RevDEknn N = 25 × 10
generations, 30 s evaluations) for the initial population and ``--generations`` more, in a fresh
SQLite file, as a child process; then reads the lineage and prints, as JSON and as a table:

- the wall time of generation 0 (50 robots) and of each later generation (25 robots),
- the share of the coordinator's wall time spent outside the jobs (its own bookkeeping: planning,
  writing, selecting), as the coordinator reports it,
- the coordinator's peak resident memory (the ``evogait`` process; Ray workers are separate),
- the database size, the projected wall time of a full paper run (800 robots) on this machine,
  and the core-hours of a paper run and of the paper's study (2 modes × 10 repetitions), from
  the measured per-robot cost.

Usage: ``python scripts/paper_generation.py [--generations 1] [--out DIR] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

STUDY = """\
name: paper-generation
modes: [evolution+learning]
repetitions: 1
seed: 0
evolution:
  population_size: 50
  offspring_size: 25
  generations: {generations}
learner:
  population_size: 25
  generations: 10
simulation:
  time_s: {time_s}
"""

PAPER_ROBOTS = 50 + 25 * 30
PAPER_REPETITIONS = 10
#: An Evolution Only robot costs one evaluation where a learning robot costs 250.
EVOLUTION_ONLY_SHARE = 1 / 250


def measure(generations: int, out: Path, time_s: float = 30.0) -> dict[str, Any]:
    out.mkdir(parents=True, exist_ok=True)
    study = out / "paper-generation.yaml"
    study.write_text(STUDY.format(generations=generations, time_s=time_s))
    db = out / "paper-generation.db"
    for leftover in out.glob("paper-generation.db*"):
        leftover.unlink()
    evogait = [sys.executable, "-m", "evogait"]
    started = time.perf_counter()
    done = subprocess.run(
        [*evogait, "run", str(study), "--db", f"sqlite:///{db}", "--quiet"],
        capture_output=True,
        text=True,
        check=False,
        cwd=out,
    )
    wall_s = time.perf_counter() - started
    if done.returncode != 0:
        raise SystemExit(f"evogait run failed ({done.returncode}):\n{done.stderr[-2000:]}")
    peak_mib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024  # KiB on Linux
    busy = re.search(r"(\d+) jobs in ([\d.]+) s; coordinator busy ([\d.]+) %", done.stderr)
    assert busy is not None, done.stderr

    query = (
        "SELECT g.generation, g.finished_at, g.max_fitness, g.mean_fitness, r.started_at"
        " FROM generations g JOIN runs r USING (run_id) ORDER BY g.generation"
    )
    rows = json.loads(
        subprocess.run(
            [*evogait, "sql", query, "--db", f"sqlite:///{db}", "--format", "json"],
            capture_output=True,
            text=True,
            check=True,
            cwd=out,
        ).stdout
    )
    trials = json.loads(
        subprocess.run(
            [
                *evogait,
                "sql",
                "SELECT count(*) AS n FROM learning_trials",
                "--db",
                f"sqlite:///{db}",
                "--format",
                "json",
            ],
            capture_output=True,
            text=True,
            check=True,
            cwd=out,
        ).stdout
    )[0]["n"]

    def seconds(a: str, b: str) -> float:
        from datetime import datetime

        return (datetime.fromisoformat(b) - datetime.fromisoformat(a)).total_seconds()

    generation_s = [seconds(rows[0]["started_at"], rows[0]["finished_at"])] + [
        seconds(rows[i - 1]["finished_at"], rows[i]["finished_at"]) for i in range(1, len(rows))
    ]
    robots = 50 + 25 * generations
    per_robot_s = sum(generation_s) / robots  # wall seconds per robot on this machine
    cpus = os.cpu_count() or 1
    run_core_h = per_robot_s * cpus * PAPER_ROBOTS / 3600
    return {
        "evaluation_time_s": time_s,
        "machine": {"cpus": os.cpu_count(), "load_before": os.getloadavg()},
        "robots": robots,
        "learning_trials": trials,
        "wall_s": wall_s,
        "generation_wall_s": generation_s,
        "jobs": int(busy[1]),
        "coordinator_wall_s": float(busy[2]),
        "coordinator_busy_percent": float(busy[3]),
        "coordinator_peak_mib": peak_mib,
        "database_mib": sum(p.stat().st_size for p in out.glob("paper-generation.db*")) / 2**20,
        "projected_paper_run_h": per_robot_s * PAPER_ROBOTS / 3600,
        "paper_run_core_hours": run_core_h,
        # 10 learning runs plus 10 Evolution Only runs (1/250 of the evaluations each).
        "paper_study_core_hours": PAPER_REPETITIONS * run_core_h * (1 + EVOLUTION_ONLY_SHARE),
        "best_speed_cm_s": [
            None if r["max_fitness"] is None else 100 * r["max_fitness"] for r in rows
        ],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--generations", type=int, default=1)
    parser.add_argument(
        "--time", type=float, default=30.0, help="evaluation time in s (30: the paper's)"
    )
    parser.add_argument("--out", type=Path, default=None, help="keep the database here")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="evogait-paper-"))
    try:
        report = measure(args.generations, out, args.time)
    finally:
        if args.out is None:
            shutil.rmtree(out, ignore_errors=True)
    if args.json:
        print(json.dumps(report, indent=2))
        return
    for key, value in report.items():
        print(f"{key:28} {value}")


if __name__ == "__main__":
    main()
