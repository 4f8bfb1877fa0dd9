"""``evogait evaluate``: develop a genotype and measure its speed under one or many brains."""

from __future__ import annotations

import json
import math
import time
from typing import Annotated, Any

import numpy as np
import typer

from evogait.cli.errors import fail, reported
from evogait.cli.io import read_genotype, read_text, source_name
from evogait.core.body import develop
from evogait.simulation import SimulationSettings

FileArgument = Annotated[str, typer.Argument(help="A genotype JSON file, or - for stdin.")]
WeightsOption = Annotated[
    str | None,
    typer.Option(
        "--weights",
        help="A JSON file with a list of weight vectors (3 numbers in [-1, 1] per hinge); "
        "default: the genotype's own brain.",
    ),
]
TimeOption = Annotated[
    float | None, typer.Option("--time", help="Simulated seconds per evaluation (default 30).")
]
ThreadsOption = Annotated[
    int | None, typer.Option("--threads", help="Simulation threads (default: all cores).")
]


def parse_weights(text: str, n_hinges: int) -> np.ndarray:
    """A JSON list of weight vectors (or one vector) as a (K, 3n) array; ``ValueError`` if bad.

    The message names the offending entry (``weights[1][4]``).
    """
    try:
        document = json.loads(text)
    except json.JSONDecodeError as error:
        raise ValueError(f"not JSON: {error.msg} at line {error.lineno}") from None
    if isinstance(document, list) and all(_is_number(v) for v in document) and document:
        document = [document]  # one bare vector
    if not isinstance(document, list) or not document:
        raise ValueError("weights: expected a non-empty list of weight vectors")
    width = 3 * n_hinges
    for k, vector in enumerate(document):
        if not isinstance(vector, list):
            raise ValueError(f"weights[{k}]: expected a list of {width} numbers")
        if len(vector) != width:
            raise ValueError(
                f"weights[{k}]: expected {width} numbers (3 per hinge, {n_hinges} hinges), "
                f"got {len(vector)}"
            )
        for j, value in enumerate(vector):
            if not _is_number(value):
                raise ValueError(f"weights[{k}][{j}]: not a number: {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"weights[{k}][{j}]: not a finite number: {value!r}")
            if not -1.0 <= value <= 1.0:
                raise ValueError(f"weights[{k}][{j}]: {value!r} is outside [-1, 1]")
    return np.asarray(document, dtype=np.float64).reshape(len(document), width)


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def evaluate_command(
    genotype_file: FileArgument,
    weights_file: WeightsOption = None,
    time_s: TimeOption = None,
    threads: ThreadsOption = None,
) -> None:
    """Develop FILE and print its speed under its own brain or each vector of --weights, as JSON.

    Keys: valid, results (speed_m_s, speed_cm_s, stable), sim_seconds, wall_seconds, timestep.

    An invalid body (overlapping itself at rest) has no results.
    """
    from evogait_worker.bench import available_cores
    from evogait_worker.engine import Engine

    if time_s is not None and not (math.isfinite(time_s) and time_s > 0):
        fail(f"--time: must be a positive number of seconds, got {time_s}")
    if threads is not None and threads < 1:
        fail(f"--threads: must be at least 1, got {threads}")
    genotype = read_genotype(genotype_file)
    body = develop(genotype)
    if weights_file is None:
        weights = body.brain_weights().reshape(1, -1)
    else:
        text = read_text(weights_file)
        with reported(source_name(weights_file)):
            weights = parse_weights(text, body.num_hinges)
    settings = SimulationSettings() if time_s is None else SimulationSettings(time_s=time_s)
    started = time.perf_counter()
    engine = Engine(body, settings, threads or available_cores())
    evaluation = engine.evaluate(weights)
    wall = time.perf_counter() - started
    report = {
        "valid": evaluation.valid,
        "results": [
            {"speed_m_s": o.speed_m_s, "speed_cm_s": o.speed_m_s * 100.0, "stable": o.stable}
            for o in evaluation.results
        ],
        "sim_seconds": evaluation.simulated_s,
        "wall_seconds": wall,
        "timestep": evaluation.timestep_s,
    }
    typer.echo(json.dumps(report))
