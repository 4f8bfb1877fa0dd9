"""``evogait submit``, ``work`` and ``cancel``: the lineage database as the job queue."""

from __future__ import annotations

import time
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
    queue_runs,
    report_overhead,
    work_runs,
)
from evogait.config import RunConfig, load_study
from evogait.dispatch import Dispatcher
from evogait.lineage import RunStatus
from evogait.lineage.queue import RunQueue, cancel_runs


def submit_command(
    configs: Annotated[list[Path], typer.Argument(help="One or more YAML/TOML study files.")],
    repetitions: Annotated[
        int | None,
        typer.Option(
            "--repetitions", min=1, help="Override each study's repetitions.", show_default=False
        ),
    ] = None,
    name: Annotated[
        str | None,
        typer.Option(
            "--name", help="The batch name (default: each study's name).", show_default=False
        ),
    ] = None,
    db: DbOption = None,
) -> None:
    """Queue every (mode, repetition) run of the studies; prints the run ids, one per line."""
    with reported():
        studies = [load_study(path) for path in configs]
    with open_store(db) as store, reported(), store.transaction() as unit:
        ids = [
            (run_id, name or study.name)
            for study in studies
            for run_id in queue_runs(unit, study.runs(repetitions), name or study.name)
        ]
    for run_id, _ in ids:
        typer.echo(run_id)
    batches = sorted({batch for _, batch in ids})
    err.print(f"queued {len(ids)} runs in batch {', '.join(batches)}")


def work_command(
    max_runs: Annotated[
        int, typer.Option("--max-runs", min=1, help="Runs worked at once by this coordinator.")
    ] = 4,
    follow: Annotated[
        bool, typer.Option("--follow", help="Keep waiting for new runs when the queue is empty.")
    ] = False,
    batch: Annotated[
        str | None, typer.Option("--batch", help="Only runs of this batch.", show_default=False)
    ] = None,
    poll_seconds: Annotated[
        float, typer.Option("--poll-seconds", min=0.1, help="Queue polling period when idle.")
    ] = 10.0,
    db: DbOption = None,
    address: AddressOption = None,
    dispatcher: DispatcherOption = "ray",
    lease_seconds: LeaseOption = DEFAULT_LEASE_S,
    quiet: QuietOption = False,
) -> None:
    """Claim queued runs (and runs whose coordinator died) and work them until all are done.

    Without --follow it returns once no run is queued or running; while other coordinators
    hold runs it keeps polling, so that it can take over a run whose coordinator died.
    """
    with open_store(db) as store, exclusive_on_sqlite(store) as exclusive:
        with reported():
            queue = RunQueue(store, coordinator_name(), lease_seconds)
        workers: Dispatcher | None = None
        worked = 0
        while True:
            with reported():
                claimed = queue.claim(max_runs, batch=batch, force=exclusive)
            if not claimed:
                # Runs still under another coordinator's lease stay ours to finish should it
                # die; wait for them to end or for their leases to expire.
                if not follow and not store.list_runs(status=RunStatus.RUNNING, batch=batch):
                    break
                time.sleep(poll_seconds)
                continue
            runs = [
                (rid, RunConfig.model_validate_json(store.get_run(rid).config)) for rid in claimed
            ]
            for rid in claimed:
                log(f"{queue.owner} claimed run {rid}")
            if workers is None:
                with reported():
                    workers = make_dispatcher(dispatcher, runs[0][1].workers, address)
            report_overhead(work_runs(store, queue, runs, workers, quiet=quiet))
            worked += len(claimed)
        err.print(f"{queue.owner}: the queue is empty; worked {worked} runs")


def cancel_command(
    run_ids: Annotated[
        list[int] | None, typer.Argument(help="Runs to cancel.", show_default=False)
    ] = None,
    batch: Annotated[
        str | None,
        typer.Option("--batch", help="Cancel every open run of this batch.", show_default=False),
    ] = None,
    db: DbOption = None,
) -> None:
    """Cancel queued or running runs; a coordinator working one stops at its next renewal."""
    if not run_ids and batch is None:
        fail("name the RUN_IDs to cancel, or --batch NAME")
    with open_store(db) as store, reported():
        cancelled = cancel_runs(store, run_ids=run_ids or (), batch=batch)
    err.print(f"cancelled {len(cancelled)} runs: {' '.join(map(str, cancelled)) or '—'}")
