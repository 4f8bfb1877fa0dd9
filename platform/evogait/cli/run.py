"""``evogait run``, ``resume`` and ``status``: the main job and its bookkeeping."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from evogait.cli.errors import fail, reported
from evogait.cli.working import (
    DEFAULT_LEASE_S,
    AddressOption,
    DbOption,
    DispatcherOption,
    LeaseOption,
    QuietOption,
    coordinator_name,
    err,
    exclusive_on_sqlite,
    log,
    make_dispatcher,
    open_store,
    print_summary,
    queue_runs,
    report_overhead,
    summary_rows,
    work_runs,
)
from evogait.config import RunConfig, StudyConfig, load_preset, load_study
from evogait.lineage import RunStatus
from evogait.lineage.queue import RunQueue


def load_config(config: Path | None, preset: str | None) -> StudyConfig:
    with reported():
        if config is not None and preset is not None:
            fail("give either a CONFIG file or --preset, not both")
        return load_study(config) if config is not None else load_preset(preset or "quick")


ConfigArgument = Annotated[
    Path | None,
    typer.Argument(
        help="A YAML or TOML study file (default: the 'quick' preset).", show_default=False
    ),
]
PresetOption = Annotated[
    str | None, typer.Option("--preset", help="'quick' or 'paper'.", show_default=False)
]
RepetitionsOption = Annotated[
    int | None,
    typer.Option(
        "--repetitions", min=1, help="Override the study's repetitions.", show_default=False
    ),
]


def run_command(
    config: ConfigArgument = None,
    preset: PresetOption = None,
    repetitions: RepetitionsOption = None,
    db: DbOption = None,
    address: AddressOption = None,
    dispatcher: DispatcherOption = "ray",
    lease_seconds: LeaseOption = DEFAULT_LEASE_S,
    quiet: QuietOption = False,
) -> None:
    """Evolve robots: every (mode, repetition) of the study as one run, worked at once."""
    study = load_config(config, preset)
    runs = study.runs(repetitions)
    with open_store(db) as store, exclusive_on_sqlite(store) as exclusive:
        with reported():
            workers = make_dispatcher(dispatcher, study.workers, address)
            queue = RunQueue(store, coordinator_name(), lease_seconds)
            with store.transaction() as unit:
                ids = queue_runs(unit, runs, study.name)
            queue.claim(run_ids=ids, force=exclusive)
        err.print(f"runs {', '.join(map(str, ids))} in {store.url}")
        stats = work_runs(store, queue, list(zip(ids, runs, strict=True)), workers, quiet=quiet)
        records = [store.get_run(i) for i in ids]
        print_summary(summary_rows(store, records))
        report_overhead(stats)
        if any(record.status is not RunStatus.FINISHED for record in records):
            raise typer.Exit(1)


def _resumable_config(stored: RunConfig, config_file: Path | None, run_id: int) -> RunConfig:
    """The stored config, with the safe changes of ``config_file`` applied."""
    if config_file is None:
        return stored
    with reported():
        changed = load_study(config_file).run_like(stored)
    unsafe = stored.unsafe_changes(changed)
    if unsafe:
        fail(
            f"{config_file}: changes {', '.join(unsafe)} of run {run_id}; a resumed run may "
            f"only change generations and worker settings"
        )
    return changed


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
    lease_seconds: LeaseOption = DEFAULT_LEASE_S,
    quiet: QuietOption = False,
) -> None:
    """Continue interrupted runs from their last committed generation."""
    with open_store(db) as store, exclusive_on_sqlite(store) as exclusive:
        runs: list[tuple[int, RunConfig]] = []
        for run_id in run_ids:
            with reported():
                record = store.get_run(run_id)
            stored = RunConfig.model_validate_json(record.config)
            if record.config_hash != stored.config_hash():
                fail(f"run {run_id}: its stored config does not match its config hash")
            if record.status is RunStatus.CANCELLED:
                fail(f"run {run_id} was cancelled")
            config = _resumable_config(stored, config_file, run_id)
            if generations is not None:
                evolution = config.evolution.model_copy(update={"generations": generations})
                config = config.model_copy(update={"evolution": evolution})
            done = store.generations(run_id)
            if done and config.evolution.generations < done[-1].generation:
                fail(
                    f"--generations: run {run_id} already has {done[-1].generation} "
                    f"generations; it can only be extended"
                )
            if record.status is RunStatus.FINISHED:
                if config.evolution.generations == stored.evolution.generations:
                    fail(f"run {run_id} has finished; pass --generations to extend it")
                store.set_run_status(run_id, RunStatus.QUEUED)
            if config != stored:
                store.update_run_config(
                    run_id, config=config.model_dump_json(), config_hash=config.config_hash()
                )
            runs.append((run_id, config))
        with reported():
            workers = make_dispatcher(dispatcher, runs[0][1].workers, address)
            queue = RunQueue(store, coordinator_name(), lease_seconds)
            claimed = set(queue.claim(run_ids=run_ids, force=exclusive))
        for run_id in run_ids:
            if run_id not in claimed:
                record = store.get_run(run_id)
                fail(
                    f"run {run_id} is being worked by {record.lease_owner} (lease until "
                    f"{record.lease_expires_at:%Y-%m-%d %H:%M:%S} UTC)"
                )
            log(f"{queue.owner} claimed run {run_id}")
        stats = work_runs(store, queue, runs, workers, quiet=quiet)
        print_summary(summary_rows(store, [store.get_run(i) for i, _ in runs]))
        report_overhead(stats)


def status_command(
    db: DbOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="Machine-readable output.")] = False,
) -> None:
    """List the runs in the lineage database, grouped by batch, with their best speeds."""
    with open_store(db) as store, reported():
        rows = summary_rows(store, store.list_runs())
    if as_json:
        typer.echo(json.dumps(rows))
    else:
        print_summary(rows)
