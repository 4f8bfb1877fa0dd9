"""Learning study: RevDEknn on the reference bodies, and what its surrogate brings.

The results are in docs/learning.md.

For every reference body and seed, one learning job per variant, all at the same number of
evaluations (N + 9·N = 250 at the paper's N = 25, G = 10):

- ``knn``: RevDEknn, the paper's method: the surrogate picks N of the 3N candidates;
- ``random``: RevDE without the surrogate: N of the 3N candidates picked at random, G generations;
- ``all``: plain RevDE: all 3N candidates evaluated, with as many generations as the same budget
  allows (1 + (G − 1)/3, i.e. 4 at G = 10: 25 + 3·75 = 250 evaluations).

Prints a Markdown table (inherited and learned speeds in cm/s, learning delta, wall time per job)
and writes every row as JSON. Run from the repository root:

    .venv/bin/python scripts/learning_study.py --time 30 --seeds 0 1 2 --threads 2 --out study.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform as host
import statistics
import subprocess
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "platform"), str(ROOT / "workers")]

from evogait.core.genome import genotype_to_dict  # noqa: E402
from evogait.jobs import LearnerConfig, LearningJob  # noqa: E402
from evogait.references import REFERENCE_BODIES, reference_genotype  # noqa: E402
from evogait.simulation import SimulationSettings  # noqa: E402
from evogait_worker.learning import run_learning_job  # noqa: E402

VARIANTS = ("knn", "random", "all")


def learner_for(variant: str, population: int, generations: int) -> LearnerConfig:
    """The variant's config at the budget of RevDEknn with ``generations`` generations."""
    if variant == "all":
        # N + g·3N = N + (G − 1)·N  ⇔  g = (G − 1)/3: the same budget when 3 divides G − 1.
        if (generations - 1) % 3:
            raise SystemExit("--generations: G − 1 must be a multiple of 3 for the 'all' variant")
        return LearnerConfig(
            population_size=population, generations=1 + (generations - 1) // 3, selection="all"
        )
    return LearnerConfig(population_size=population, generations=generations, selection=variant)


def machine() -> dict[str, Any]:
    model = next(
        (
            line.split(":", 1)[1].strip()
            for line in subprocess.run(
                ["lscpu"], capture_output=True, text=True, check=False
            ).stdout.splitlines()
            if line.startswith("Model name")
        ),
        host.processor(),
    )
    return {"cpu": model, "cores": os.cpu_count(), "load_average": os.getloadavg()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--time", type=float, default=30.0, help="simulated seconds per evaluation")
    parser.add_argument("--population", type=int, default=25)
    parser.add_argument("--generations", type=int, default=10)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--bodies", nargs="+", default=None, help="reference body names")
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=VARIANTS)
    parser.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--out", type=Path, default=None, help="write the rows as JSON here")
    parser.add_argument(
        "--tabulate", type=Path, nargs="+", default=None, help="only print the tables of saved runs"
    )
    args = parser.parse_args()
    if args.tabulate:
        saved = [saved_rows(p.read_text(encoding="utf-8")) for p in args.tabulate]
        rows_of_all = [row for rows in saved for row in rows]
        print(table(rows_of_all) + "\n\n" + comparison(rows_of_all))
        return

    names = args.bodies or list(REFERENCE_BODIES)
    settings = SimulationSettings(time_s=args.time)
    rows: list[dict[str, Any]] = []
    before = machine()
    print(f"machine: {before}", file=sys.stderr)
    documents = {name: genotype_to_dict(reference_genotype(name)) for name in names}
    # Seeds outermost, so that a study stopped early still has whole seeds for every body.
    for seed in args.seeds:
        for name, document in documents.items():
            for variant in args.variants:
                job = LearningJob(
                    job_id=f"{name}/{variant}/{seed}",
                    genotype=document,
                    settings=settings,
                    learner=learner_for(variant, args.population, args.generations),
                    seed=seed,
                )
                result = run_learning_job(job, threads=args.threads)
                row = {
                    "body": name,
                    "seed": seed,
                    "variant": variant,
                    "generations": job.learner.generations,
                    "evaluations": result.evaluations,
                    "hinges": result.hinges,
                    "valid": result.valid,
                    "inherited_cm_s": _cm(result.inherited_speed_m_s),
                    "learned_cm_s": _cm(result.learned_speed_m_s),
                    "delta_cm_s": _cm(result.learning_delta_m_s),
                    # The best of the initial population: how much of the delta the noise around
                    # the inherited brain finds before any RevDE generation.
                    "initial_best_cm_s": _cm(
                        max(
                            (
                                t.speed_m_s
                                for t in result.trials
                                if t.generation == 0 and t.speed_m_s is not None
                            ),
                            default=None,
                        )
                    ),
                    "unstable": result.unstable_evaluations,
                    "wall_s": result.timings.wall_s,
                    "simulation_wall_s": result.timings.simulation_wall_s,
                }
                rows.append(row)
                print(json.dumps(row), file=sys.stderr, flush=True)
    after = machine()
    report = {
        "settings": settings.model_dump(),
        "threads": args.threads,
        "machine_before": before,
        "machine_after": after,
        "rows": rows,
    }
    if args.out is not None:
        args.out.write_text(json.dumps(report, indent=1), encoding="utf-8")
    print(table(rows) + "\n\n" + comparison(rows))


def saved_rows(text: str) -> list[dict[str, Any]]:
    """The rows of a saved report (``--out``), or of a stderr log (one JSON row per line)."""
    try:
        rows: list[dict[str, Any]] = json.loads(text)["rows"]
    except json.JSONDecodeError:
        rows = [json.loads(line) for line in text.splitlines() if line.startswith("{")]
    return rows


def _cm(value: float | None) -> float | None:
    return None if value is None else 100.0 * value


def _median_or_dash(values: list[float | None]) -> str:
    known = [v for v in values if v is not None]
    return f"{statistics.median(known):.2f}" if known else "–"


def table(rows: list[dict[str, Any]]) -> str:
    """Per body and variant: medians over seeds of the speeds (cm/s) and the job's wall time."""
    lines = [
        "| body | variant | evaluations | seeds | inherited cm/s | learned cm/s (median, min–max)"
        " | delta cm/s | best of generation 0 cm/s | wall s per job |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    keys = sorted(
        {(r["body"], r["variant"]) for r in rows}, key=lambda k: (k[0], VARIANTS.index(k[1]))
    )
    for body, variant in keys:
        group = [r for r in rows if r["body"] == body and r["variant"] == variant and r["valid"]]
        if not group:
            lines.append(f"| {body} | {variant} | – | – | invalid body | – | – | – | – |")
            continue
        learned = [r["learned_cm_s"] for r in group]
        lines.append(
            f"| {body} ({group[0]['hinges']} hinges) | {variant} | {group[0]['evaluations']} "
            f"| {len(group)} "
            f"| {statistics.median(r['inherited_cm_s'] for r in group):.2f} "
            f"| {statistics.median(learned):.2f} ({min(learned):.2f}–{max(learned):.2f}) "
            f"| {statistics.median(r['delta_cm_s'] for r in group):.2f} "
            f"| {_median_or_dash([r.get('initial_best_cm_s') for r in group])} "
            f"| {statistics.median(r['wall_s'] for r in group):.1f} |"
        )
    return "\n".join(lines)


def comparison(rows: list[dict[str, Any]]) -> str:
    """Paired by (body, seed): how often RevDEknn's learned speed beats each surrogate-free
    variant's (they share the initial population), and the median paired difference in cm/s."""
    learned = {(r["body"], r["seed"], r["variant"]): r["learned_cm_s"] for r in rows if r["valid"]}
    bodies = sorted({r["body"] for r in rows})
    lines = [
        "| body | RevDEknn vs | pairs | RevDEknn faster | equal | median difference cm/s |",
        "|---|---|---|---|---|---|",
    ]
    for other in ("random", "all"):
        for body in [*bodies, "all bodies"]:
            pairs = [
                (value, learned[(b, seed, other)])
                for (b, seed, variant), value in learned.items()
                if variant == "knn" and (b, seed, other) in learned and body in (b, "all bodies")
            ]
            if not pairs:
                continue
            faster = sum(a > b for a, b in pairs)
            equal = sum(a == b for a, b in pairs)
            median = statistics.median(a - b for a, b in pairs)
            lines.append(
                f"| {body} | {other} | {len(pairs)} | {faster} | {equal} | {median:+.2f} |"
            )
    return "\n".join(lines)


if __name__ == "__main__":
    main()
