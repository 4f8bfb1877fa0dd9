"""``evogait run``, ``resume`` and ``status``: the main job and its bookkeeping."""

from __future__ import annotations

import functools
import json
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any, Literal

import typer
from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Table

from evogait.cli.errors import fail, reported
from evogait.config import RunConfig, StudyConfig, WorkerConfig, load_preset, load_study
from evogait.coordinator import Coordinator, CoordinatorStats, RunProgress
from evogait.dispatch import Dispatcher, LocalDispatcher
from evogait.lineage import LineageStore, RunRecord, RunStatus
from evogait.recording import StoreLineage
from evogait.run_state import RunState

DbOption = Annotated[
    str | None,
    typer.Option(
        "--db",
        help="Database URL (default: $EVOGAIT_DATABASE_URL, else sqlite:///evogait.db).",
        show_default=False,
    ),
]
AddressOption = Annotated[
    str | None,
    typer.Option(
        "--address",
        help="Ray cluster address (default: $RAY_ADDRESS, else a local Ray runtime).",
        show_default=False,
    ),
]
DispatcherName = Literal["ray", "local"]
DispatcherOption = Annotated[
    str,
    typer.Option(
        "--dispatcher", help="Where jobs run: 'ray' (default) or 'local' (in this process)."
    ),
]
QuietOption = Annotated[bool, typer.Option("--quiet", "-q", help="No progress display.")]

_err = Console(stderr=True)


@contextmanager
def open_store(db: str | None) -> Iterator[LineageStore]:
    with reported():
        store = LineageStore.open(db)
    try:
        yield store
    finally:
        store.close()


def make_dispatcher(kind: str, workers: WorkerConfig, address: str | None) -> Dispatcher:
    """The CLI picks the concrete adapters: the worker's executor over Ray or in-process."""
    from evogait_worker.execute import execute  # the worker side (MuJoCo) loads only here

    executor = functools.partial(execute, threads=workers.threads_per_job)
    if kind == "local":
        return LocalDispatcher(executor)
    if kind != "ray":
        fail(f"--dispatcher: expected 'ray' or 'local', got {kind!r}")
    from evogait.dispatch.ray_dispatcher import RayDispatcher

    return RayDispatcher(
        executor,
        address=address,
        num_cpus=workers.cpus_per_job,
        max_retries=workers.max_retries,
        capacity=workers.max_in_flight,
    )


class ProgressDisplay:
    """One Rich progress row per run: robots done, generation, best and mean speed, ETA."""

    def __init__(self, progress: Progress) -> None:
        self._progress = progress
        self._tasks: dict[int, TaskID] = {}

    def __call__(self, event: RunProgress) -> None:
        best = "—" if event.best is None else f"{100 * event.best:.2f}"
        mean = "—" if event.mean is None else f"{100 * event.mean:.2f}"
        state = "failed" if event.failed else ("done" if event.finished else "")
        info = f"gen {event.generation}/{event.generations}  best {best}  mean {mean} cm/s  {state}"
        if event.run_id not in self._tasks:
            self._tasks[event.run_id] = self._progress.add_task(
                f"run {event.run_id} {event.name}", total=event.robots_total, info=info
            )
        self._progress.update(self._tasks[event.run_id], completed=event.robots_done, info=info)


def work_runs(
    store: LineageStore,
    runs: Sequence[tuple[int, RunConfig]],
    dispatcher: Dispatcher,
    *,
    quiet: bool,
) -> CoordinatorStats:
    """Work ``runs`` to their end with a progress display; Ctrl-C stops cleanly."""
    lineage = StoreLineage(store, {rid: cfg.evolution.max_modules for rid, cfg in runs})
    states = [(RunState(rid, cfg), cfg.name) for rid, cfg in runs]
    progress = Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[info]}"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=_err,
        disable=quiet,
    )
    coordinator = Coordinator(lineage, dispatcher, states, ProgressDisplay(progress))
    try:
        with progress, reported():
            stats = coordinator.work()
    except KeyboardInterrupt:
        dispatcher.close()
        for rid, _ in runs:
            if store.get_run(rid).status is RunStatus.RUNNING:
                store.set_run_status(rid, RunStatus.QUEUED)
        ids = " ".join(str(rid) for rid, _ in runs)
        print(
            f"interrupted: every finished generation and job result is committed; "
            f"resume with: evogait resume {ids}",
            file=sys.stderr,
        )
        raise typer.Exit(130) from None
    finally:
        dispatcher.close()
    for rid, error in coordinator.failures.items():
        print(f"error: run {rid} failed: {error}", file=sys.stderr)
    return stats


def summary_rows(store: LineageStore, records: Sequence[RunRecord]) -> list[dict[str, Any]]:
    rows = []
    for record in records:
        config = RunConfig.model_validate_json(record.config)
        generations = store.generations(record.run_id)
        last = generations[-1] if generations else None
        rows.append(
            {
                "run_id": record.run_id,
                "name": record.name,
                "batch": record.batch,
                "mode": record.mode,
                "status": str(record.status),
                "generation": None if last is None else last.generation,
                "generations": config.evolution.generations,
                "max_fitness_m_s": None if last is None else last.max_fitness,
                "mean_fitness_m_s": None if last is None else last.mean_fitness,
                "error": record.error,
            }
        )
    return rows


def print_summary(rows: Sequence[dict[str, Any]]) -> None:
    table = Table("run", "name", "mode", "status", "generation", "best cm/s", "mean cm/s")
    for row in rows:
        generation = "—" if row["generation"] is None else str(row["generation"])
        best, mean = row["max_fitness_m_s"], row["mean_fitness_m_s"]
        table.add_row(
            str(row["run_id"]),
            row["name"],
            row["mode"],
            row["status"],
            f"{generation}/{row['generations']}",
            "—" if best is None else f"{100 * best:.2f}",
            "—" if mean is None else f"{100 * mean:.2f}",
        )
    Console().print(table)


def _study(config: Path | None, preset: str | None) -> StudyConfig:
    with reported():
        if config is not None and preset is not None:
            fail("give either a CONFIG file or --preset, not both")
        return load_study(config) if config is not None else load_preset(preset or "quick")


def run_command(
    config: Annotated[
        Path | None,
        typer.Argument(
            help="A YAML or TOML study file (default: the 'quick' preset).", show_default=False
        ),
    ] = None,
    preset: Annotated[
        str | None, typer.Option("--preset", help="'quick' or 'paper'.", show_default=False)
    ] = None,
    repetitions: Annotated[
        int | None,
        typer.Option(
            "--repetitions", min=1, help="Override the study's repetitions.", show_default=False
        ),
    ] = None,
    db: DbOption = None,
    address: AddressOption = None,
    dispatcher: DispatcherOption = "ray",
    quiet: QuietOption = False,
) -> None:
    """Evolve robots: every (mode, repetition) of the study as one run, worked at once."""
    study = _study(config, preset)
    runs = study.runs(repetitions)
    with open_store(db) as store:
        with reported():
            workers = make_dispatcher(dispatcher, study.workers, address)
            ids = [
                store.create_run(
                    name=run.name,
                    mode=run.mode,
                    seed=run.seed,
                    config=run.model_dump_json(),
                    config_hash=run.config_hash(),
                    batch=study.name,
                    status=RunStatus.RUNNING,
                )
                for run in runs
            ]
        _err.print(f"runs {', '.join(map(str, ids))} in {store.url}")
        stats = work_runs(store, list(zip(ids, runs, strict=True)), workers, quiet=quiet)
        print_summary(summary_rows(store, [store.get_run(i) for i in ids]))
        _report_overhead(stats)
        if any(store.get_run(i).status is RunStatus.FAILED for i in ids):
            raise typer.Exit(1)


def _report_overhead(stats: CoordinatorStats) -> None:
    if stats.wall_s > 0:
        share = 100 * stats.overhead_s / stats.wall_s
        _err.print(
            f"{stats.jobs} jobs in {stats.wall_s:.1f} s; coordinator busy {share:.1f} % of it"
        )


def resume_command(
    run_ids: Annotated[list[int], typer.Argument(help="The runs to resume.")],
    config_file: Annotated[
        Path | None,
        typer.Option(
            "--config",
            help="A changed study file: only generations and worker settings may differ.",
            show_default=False,
        ),
    ] = None,
    generations: Annotated[
        int | None,
        typer.Option(
            "--generations",
            min=0,
            help="Extend the runs to this many generations.",
            show_default=False,
        ),
    ] = None,
    db: DbOption = None,
    address: AddressOption = None,
    dispatcher: DispatcherOption = "ray",
    quiet: QuietOption = False,
) -> None:
    """Continue interrupted runs from their last committed generation."""
    with open_store(db) as store:
        runs: list[tuple[int, RunConfig]] = []
        for run_id in run_ids:
            with reported():
                record = store.get_run(run_id)
            config = RunConfig.model_validate_json(record.config)
            if record.config_hash != config.config_hash():
                fail(f"run {run_id}: its stored config does not match its config hash")
            if config_file is not None:
                with reported():
                    changed = load_study(config_file).run_like(config)
                unsafe = config.unsafe_changes(changed)
                if unsafe:
                    fail(
                        f"{config_file}: changes {', '.join(unsafe)} of run {run_id}; a resumed "
                        f"run may only change generations and worker settings"
                    )
                if generations is None:
                    generations = changed.evolution.generations
                config = config.model_copy(update={"workers": changed.workers})
                store.update_run_config(
                    run_id, config=config.model_dump_json(), config_hash=config.config_hash()
                )
            if generations is not None and generations != config.evolution.generations:
                done = store.generations(run_id)
                if done and generations < done[-1].generation:
                    fail(
                        f"--generations: run {run_id} already has {done[-1].generation} "
                        f"generations; it can only be extended"
                    )
                evolution = config.evolution.model_copy(update={"generations": generations})
                config = config.model_copy(update={"evolution": evolution})
                store.update_run_config(
                    run_id, config=config.model_dump_json(), config_hash=config.config_hash()
                )
            elif record.status is RunStatus.FINISHED:
                fail(f"run {run_id} has finished; pass --generations to extend it")
            if record.status is RunStatus.CANCELLED:
                fail(f"run {run_id} was cancelled")
            runs.append((run_id, config))
        with reported():
            workers = make_dispatcher(dispatcher, runs[0][1].workers, address)
        for run_id, _ in runs:
            store.set_run_status(run_id, RunStatus.RUNNING)
        stats = work_runs(store, runs, workers, quiet=quiet)
        print_summary(summary_rows(store, [store.get_run(i) for i, _ in runs]))
        _report_overhead(stats)


def status_command(
    db: DbOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="Machine-readable output.")] = False,
) -> None:
    """List the runs in the lineage database with their progress and best speeds."""
    with open_store(db) as store, reported():
        rows = summary_rows(store, store.list_runs())
    if as_json:
        typer.echo(json.dumps(rows))
    else:
        print_summary(rows)
