"""``evogait learn``: lifetime learning of one robot's gait with RevDEknn, in this process."""

from __future__ import annotations

import csv
import json
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer
from pydantic import ValidationError
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from evogait.cli.errors import fail, reported
from evogait.cli.io import read_genotype
from evogait.config import validation_problem
from evogait.core.genome import genotype_to_dict
from evogait.core.revdeknn import DEFAULT_GENERATIONS
from evogait.core.revdeknn import Progress as LearnerProgress
from evogait.jobs import LearnerConfig, LearningJob, LearningResult
from evogait.simulation import SimulationSettings

#: Where a model field comes from on this command line, to name the option in an error.
OPTION_OF_FIELD = {
    "time_s": "--time",
    "generations": "--generations",
    "learner.generations": "--generations",
    "settings.time_s": "--time",
}


def one_line(error: ValidationError) -> str:
    """The first problem of a validation error as ``field: message`` (the option if it has one)."""
    where, message = validation_problem(error)
    if not where:
        return message  # a model-level check, whose message already names its field
    return f"{OPTION_OF_FIELD.get(where, where)}: {message}"


@contextmanager
def validated() -> Iterator[None]:
    try:
        yield
    except ValidationError as error:
        fail(one_line(error))


def write_trials(path: Path, result: LearningResult) -> None:
    """One CSV row per trial: its index, generation, speed, prediction, stability, weights."""
    width = len(result.inherited_weights)
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(
            ["trial", "generation", "speed_m_s", "predicted_speed_m_s", "stable"]
            + [f"w{i}" for i in range(width)]
        )
        for index, trial in enumerate(result.trials):
            writer.writerow(
                [
                    index,
                    trial.generation,
                    "" if trial.speed_m_s is None else repr(trial.speed_m_s),
                    "" if trial.predicted_speed_m_s is None else repr(trial.predicted_speed_m_s),
                    int(trial.stable),
                    *(repr(w) for w in trial.weights),
                ]
            )


def summary(result: LearningResult, wall_seconds: float) -> dict[str, Any]:
    return {
        "valid": result.valid,
        "inherited_speed_m_s": result.inherited_speed_m_s,
        "learned_speed_m_s": result.learned_speed_m_s,
        "learning_delta_m_s": result.learning_delta_m_s,
        "evaluations": result.evaluations,
        "best_weights": result.learned_weights,
        "wall_seconds": wall_seconds,
    }


def learn_command(
    genotype_file: Annotated[str, typer.Argument(help="A genotype JSON file, or - for stdin.")],
    seed: Annotated[int, typer.Option("--seed", min=0, help="Seed of the learner.")],
    time_s: Annotated[
        float | None,
        typer.Option("--time", help="Simulated seconds per evaluation.", show_default="30"),
    ] = None,
    generations: Annotated[
        int, typer.Option("--generations", help="RevDEknn generations, the first included.")
    ] = DEFAULT_GENERATIONS,
    threads: Annotated[
        int | None,
        typer.Option("--threads", min=1, help="Simulation threads.", show_default="all cores"),
    ] = None,
    trials_file: Annotated[
        Path | None, typer.Option("--trials", help="Write every trial to this CSV file.")
    ] = None,
) -> None:
    """Learn a robot's gait from its inherited brain (RevDEknn, SPEC §5) and print the result as
    JSON; a progress bar per generation goes to stderr."""
    # The worker package (MuJoCo) is imported only when a robot is actually simulated.
    from evogait_worker.bench import available_cores
    from evogait_worker.learning import run_learning_job

    started = time.perf_counter()
    genotype = read_genotype(genotype_file)
    with validated():
        settings = SimulationSettings() if time_s is None else SimulationSettings(time_s=time_s)
        learner = LearnerConfig(generations=generations)
        job = LearningJob(
            genotype=genotype_to_dict(genotype), settings=settings, learner=learner, seed=seed
        )
    console = Console(stderr=True)
    bar = Progress(
        TextColumn("learning"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("generations · best {task.fields[best]} cm/s"),
        TimeElapsedColumn(),
        console=console,
        transient=False,
    )
    with bar:
        task = bar.add_task("learn", total=learner.generations, best="–")

        def advance(report: LearnerProgress) -> None:
            bar.update(task, completed=report.generation + 1, best=f"{100 * report.best_speed:.2f}")

        with reported(genotype_file):
            result = run_learning_job(job, threads=threads or available_cores(), progress=advance)
        bar.update(task, completed=learner.generations)
    if trials_file is not None:
        with reported(str(trials_file)):
            write_trials(trials_file, result)
    typer.echo(json.dumps(summary(result, time.perf_counter() - started)))
