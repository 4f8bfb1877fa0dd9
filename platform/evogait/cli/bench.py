"""``evogait bench``: the evaluation engine against raw MuJoCo stepping, per reference body."""

from __future__ import annotations

import json
from typing import Annotated, Any

import typer

from evogait.cli.errors import fail
from evogait.core.body import develop
from evogait.references import REFERENCE_BODIES, reference_genotype
from evogait.simulation import SimulationSettings

#: ``--quick``: a smoke run for CI (seconds), not a measurement.
QUICK_TIME_S = 0.5
QUICK_VECTORS = 4


def bench_command(
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead of a table.")] = False,
    quick: Annotated[
        bool, typer.Option("--quick", help="A few seconds' smoke run (CI), not a measurement.")
    ] = False,
    time_s: Annotated[
        float | None, typer.Option("--time", help="Simulated seconds per evaluation (default 30).")
    ] = None,
    vectors: Annotated[
        int | None,
        typer.Option("--vectors", help="Weight vectors per body (a RevDE batch) (default 25)."),
    ] = None,
    repeats: Annotated[
        int | None,
        typer.Option("--repeats", help="Timings per figure; the best is kept (default 5)."),
    ] = None,
    threads: Annotated[
        int | None,
        typer.Option("--threads", help="Threads of the all-cores run (default: all cores)."),
    ] = None,
) -> None:
    """Per reference body: evaluations/s on 1 thread and on all cores, the ratio of pure physics
    (the ceiling: mj_step in C on one core) to the engine's end-to-end time, and thread scaling.
    """
    from evogait_worker.bench import bench_body, machine

    time_s = time_s if time_s is not None else (QUICK_TIME_S if quick else 30.0)
    vectors = vectors if vectors is not None else (QUICK_VECTORS if quick else 25)
    # best of 5: on a shared machine a burst of other work spoils single runs, mostly the scaling
    repeats = repeats if repeats is not None else (1 if quick else 5)
    if not time_s > 0:
        fail(f"--time: must be a positive number of seconds, got {time_s}")
    if vectors < 1:
        fail(f"--vectors: must be at least 1, got {vectors}")
    if repeats < 1:
        fail(f"--repeats: must be at least 1, got {repeats}")
    if threads is not None and threads < 1:
        fail(f"--threads: must be at least 1, got {threads}")
    settings = SimulationSettings(time_s=time_s)
    measured_on = machine()  # before the runs: the load is then the other work on the machine
    rows = [
        bench_body(name, develop(reference_genotype(name)), settings, vectors, threads, repeats)
        for name in REFERENCE_BODIES
    ]
    report: dict[str, Any] = {
        "machine": measured_on,
        "settings": settings.model_dump(),
        "quick": quick,
        "repeats": repeats,
        "bodies": [row.as_dict() for row in rows],
        "min_ceiling_ratio": min(r.ceiling_ratio for r in rows),
        "min_scaling": min(r.scaling for r in rows),
    }
    if as_json:
        typer.echo(json.dumps(report))
        return
    m = report["machine"]
    typer.echo(
        f"{m['cpu']}, {m['cores']} cores, MuJoCo {m['mujoco']}, load {m['load_1min']}; "
        f"{settings.time_s:g} s per "
        f"evaluation, step {settings.timestep_s:g} s ({settings.integrator}), {vectors} vectors,"
        f" best of {repeats}" + (" (quick: a smoke run, not a measurement)" if quick else "")
    )
    threads_n = rows[0].threads
    header = (
        f"{'body':<13} {'mods':>4} {'hinges':>6} {'µs/step':>8} {'evals/s 1t':>11} "
        f"{f'evals/s {threads_n}t':>11} {'ceiling ratio':>13} {'scaling':>8}"
    )
    typer.echo(header)
    for r in rows:
        typer.echo(
            f"{r.body:<13} {r.modules:>4} {r.hinges:>6} {r.us_per_step:>8.1f} "
            f"{r.evaluations_per_s_1:>11.2f} {r.evaluations_per_s_n:>11.2f} "
            f"{r.ceiling_ratio:>13.3f} {r.scaling:>8.2f}"
        )
