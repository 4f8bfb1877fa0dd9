"""Time-step convergence study of the evaluation engine (SPEC §4).

For every reference body and integrator, evaluate a fixed set of weight vectors (the body's own
brain and K−1 vectors drawn U(−1, 1) from a fixed seed) at each candidate step h and at h/4, and
compare the median speeds. A step passes when, on every body, its median speed is within the
tolerance (5 %) of the median at h/4. The default step of an integrator is the largest passing
one; the integrator chosen is the one whose default step simulates a second the fastest.

    .venv/bin/python scripts/timestep_study.py [--time 30] [--vectors 25] [--threads 2] [--json]

Prints a table (or JSON) with, per body, integrator and step: the median speed (cm/s), the
reference median at h/4, the relative difference, the unstable count, and the wall time per
simulated second of one simulation (ms). The result is recorded in docs/engine.md.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import asdict, dataclass

import numpy as np

from evogait.core.body import develop
from evogait.references import REFERENCE_BODIES, reference_genotype
from evogait.simulation import SimulationSettings
from evogait_worker.bench import bench_weights, ceiling_seconds
from evogait_worker.engine import Engine

#: Candidate steps (s): each divides the 20 Hz control period (0.05 s) into whole steps.
CANDIDATES = (0.025, 0.01, 0.005, 0.0025)
INTEGRATORS = ("implicitfast", "euler", "rk4")
TOLERANCE = 0.05


@dataclass(frozen=True)
class Row:
    body: str
    integrator: str
    timestep_s: float
    median_cm_s: float
    reference_cm_s: float
    relative_error: float
    unstable: int
    reference_unstable: int
    ms_per_sim_second: float


def run(
    settings: SimulationSettings, weights: np.ndarray, body_name: str, threads: int
) -> tuple[float, int, float]:
    """(median speed m/s, unstable count, wall ms per simulated second of one simulation)."""
    body = develop(reference_genotype(body_name))
    engine = Engine(body, settings, threads)
    start = time.perf_counter()
    result = engine.evaluate(weights)
    wall = time.perf_counter() - start
    per_sim_second = wall * threads / (len(weights) * settings.simulated_s) * 1e3
    unstable = int((~result.stable).sum())
    return float(np.median(result.speeds)), unstable, per_sim_second


def study(
    time_s: float,
    vectors: int,
    threads: int,
    candidates: tuple[float, ...],
    integrators: tuple[str, ...],
    bodies: tuple[str, ...],
) -> list[Row]:
    rows: list[Row] = []
    for name in bodies:
        body = develop(reference_genotype(name))
        rng = np.random.default_rng(2026)
        random = rng.uniform(-1.0, 1.0, (vectors - 1, 3 * body.num_hinges))
        weights = np.vstack([body.brain_weights().reshape(1, -1), random])
        for integrator in integrators:
            for h in candidates:
                fields = {"time_s": time_s, "timestep_s": h, "integrator": integrator}
                coarse = SimulationSettings.model_validate(fields)
                fine = SimulationSettings.model_validate({**fields, "timestep_s": h / 4})
                median, unstable, cost = run(coarse, weights, name, threads)
                ref, ref_unstable, _ = run(fine, weights, name, threads)
                error = abs(median - ref) / ref if ref > 0 else float("inf")
                row = Row(
                    name,
                    integrator,
                    h,
                    median * 100,
                    ref * 100,
                    error,
                    unstable,
                    ref_unstable,
                    cost,
                )
                rows.append(row)
                print(
                    f"{name:13s} {integrator:12s} h={h:<7g} median {row.median_cm_s:7.3f} cm/s"
                    f"  ref {row.reference_cm_s:7.3f}  err {error:6.1%}  unstable {unstable}"
                    f"/{ref_unstable}  {cost:6.2f} ms/sim-s",
                    file=sys.stderr,
                    flush=True,
                )
    return rows


def defaults(rows: list[Row]) -> dict[str, float | None]:
    """Per integrator, the largest step within tolerance (and stable) on every body."""
    chosen: dict[str, float | None] = {}
    for integrator in sorted({r.integrator for r in rows}):
        passing = [
            h
            for h in sorted({r.timestep_s for r in rows if r.integrator == integrator})
            if all(
                r.relative_error <= TOLERANCE and r.unstable == 0
                for r in rows
                if r.integrator == integrator and r.timestep_s == h
            )
        ]
        chosen[integrator] = max(passing) if passing else None
    return chosen


def integrator_costs(
    bodies: tuple[str, ...], integrators: tuple[str, ...], timestep_s: float, repeats: int = 3
) -> dict[str, dict[str, float]]:
    """Physics µs per step on one core, per body and integrator (the bench's ceiling loop).

    Integrators are interleaved within each repeat and the best repeat kept, so that other work
    on the machine skews them alike.
    """
    costs: dict[str, dict[str, float]] = {name: {} for name in bodies}
    for name in bodies:
        body = develop(reference_genotype(name))
        weights = bench_weights(body, 6)
        for _ in range(repeats):
            for integrator in integrators:
                fields = {"time_s": 5.0, "timestep_s": timestep_s, "integrator": integrator}
                engine = Engine(body, SimulationSettings.model_validate(fields))
                seconds = ceiling_seconds(engine, engine.controls(weights))
                per_step = seconds / (len(weights) * engine.settings.n_steps) * 1e6
                costs[name][integrator] = min(costs[name].get(integrator, per_step), per_step)
    return costs


def print_costs(costs: dict[str, dict[str, float]], integrators: tuple[str, ...]) -> None:
    print("| body | " + " | ".join(integrators) + " |")
    print("|---|" + "---|" * len(integrators))
    for name, row in costs.items():
        base = row[integrators[0]]
        cells = [f"{row[i]:.1f} µs ({row[i] / base:.2f})" for i in integrators]
        print(f"| {name} | " + " | ".join(cells) + " |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--time", type=float, default=30.0, help="simulated seconds")
    parser.add_argument("--vectors", type=int, default=25, help="weight vectors per body")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--candidates", type=float, nargs="+", default=list(CANDIDATES))
    parser.add_argument("--integrators", nargs="+", default=list(INTEGRATORS))
    parser.add_argument("--bodies", nargs="+", default=list(REFERENCE_BODIES))
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument(
        "--costs",
        type=float,
        metavar="STEP",
        help="only measure the physics cost per step of each integrator at STEP seconds",
    )
    args = parser.parse_args()
    if args.costs is not None:
        integrators = tuple(args.integrators)
        print_costs(integrator_costs(tuple(args.bodies), integrators, args.costs), integrators)
        return
    rows = study(
        args.time,
        args.vectors,
        args.threads,
        tuple(args.candidates),
        tuple(args.integrators),
        tuple(args.bodies),
    )
    chosen = defaults(rows)
    if args.json:
        print(json.dumps({"rows": [asdict(r) for r in rows], "defaults": chosen}, indent=1))
        return
    print(
        "| body | integrator | h (s) | median (cm/s) | at h/4 (cm/s) | error | unstable "
        "| ms per sim-s |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r.body} | {r.integrator} | {r.timestep_s:g} | {r.median_cm_s:.3f} | "
            f"{r.reference_cm_s:.3f} | {r.relative_error:.1%} | {r.unstable}/{r.reference_unstable}"
            f" | {r.ms_per_sim_second:.2f} |"
        )
    print()
    for integrator, h in chosen.items():
        print(f"largest step within {TOLERANCE:.0%} for {integrator}: {h}")


if __name__ == "__main__":
    main()
