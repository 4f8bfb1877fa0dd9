"""What ``run``, ``resume`` and ``work`` share: the store, the lock, leases, dispatch, progress."""

from __future__ import annotations

import fcntl
import functools
import os
import secrets
import socket
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from datetime import UTC, datetime
from typing import Annotated, Any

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

from evogait.cli.db import DatabaseOption
from evogait.cli.errors import fail, reported
from evogait.config import RunConfig, WorkerConfig
from evogait.coordinator import Coordinator, CoordinatorStats, RunProgress
from evogait.dispatch import Dispatcher, LocalDispatcher
from evogait.lineage import LineageStore, RunRecord, RunStatus, UnitOfWork
from evogait.lineage.engine import sqlite_file
from evogait.lineage.queue import RunQueue
from evogait.recording import StoreLineage
from evogait.run_state import RunState

DbOption = DatabaseOption  # the one --db option of every command that opens the lineage
AddressOption = Annotated[
    str | None,
    typer.Option(
        "--address",
        help="Ray cluster address (default: $RAY_ADDRESS, else a local Ray runtime).",
        show_default=False,
    ),
]
DispatcherOption = Annotated[
    str,
    typer.Option(
        "--dispatcher", help="Where jobs run: 'ray' (default) or 'local' (in this process)."
    ),
]
QuietOption = Annotated[bool, typer.Option("--quiet", "-q", help="No progress display.")]
LeaseOption = Annotated[
    float,
    typer.Option(
        "--lease-seconds",
        min=1.0,
        help="How long a claim on a run lasts without renewal (renewed every third of it).",
    ),
]
DEFAULT_LEASE_S = 60.0

err = Console(stderr=True)


@contextmanager
def open_store(db: str | None) -> Iterator[LineageStore]:
    with reported():
        store = LineageStore.open(db)
    try:
        yield store
    finally:
        store.close()


def queue_runs(unit: UnitOfWork, runs: Sequence[RunConfig], batch: str) -> list[int]:
    """Add ``runs`` to the queue in one unit of work; returns their ids in order."""
    return [
        unit.create_run(
            name=run.name,
            mode=run.mode,
            seed=run.seed,
            config=run.model_dump_json(),
            config_hash=run.config_hash(),
            batch=batch,
        )
        for run in runs
    ]


def coordinator_name() -> str:
    """A lease owner that no other coordinator, here or on another host, shares."""
    return f"{socket.gethostname()}:{os.getpid()}:{secrets.token_hex(3)}"


@contextmanager
def exclusive_on_sqlite(store: LineageStore) -> Iterator[bool]:
    """On a SQLite file, admit one coordinator at a time (an OS lock beside the file).

    Yields True when this process is the file's only coordinator, so that it may take over
    leases left by a coordinator that died; False on a server database, where leases rule.
    """
    path = sqlite_file(store.engine.url)
    if path is None:
        yield store.engine.url.get_backend_name() == "sqlite"  # in-memory: private
        return
    lock_path = path.with_name(path.name + ".coordinator.lock")
    with open(lock_path, "a+") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fail(
                f"{path}: another coordinator is working this SQLite file; SQLite admits one "
                f"at a time (use PostgreSQL to run several)"
            )
        try:
            yield True
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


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


class LeaseRenewal:
    """The coordinator's :class:`~evogait.coordinator.LeaseKeeper` over the run queue."""

    def __init__(self, queue: RunQueue) -> None:
        self._queue = queue

    @property
    def interval_s(self) -> float:
        return self._queue.lease_s / 3

    def renew(self, run_ids: Sequence[int]) -> set[int]:
        with reported():
            return self._queue.renew(run_ids)


class ProgressDisplay:
    """One Rich progress row per run: robots done, generation, best and mean speed, ETA."""

    def __init__(self, progress: Progress) -> None:
        self._progress = progress
        self._tasks: dict[int, TaskID] = {}

    def __call__(self, event: RunProgress) -> None:
        best = "—" if event.best is None else f"{100 * event.best:.2f}"
        mean = "—" if event.mean is None else f"{100 * event.mean:.2f}"
        state = (
            "failed" if event.failed else "lost" if event.lost else "done" if event.finished else ""
        )
        info = f"gen {event.generation}/{event.generations}  best {best}  mean {mean} cm/s  {state}"
        if event.run_id not in self._tasks:
            self._tasks[event.run_id] = self._progress.add_task(
                f"run {event.run_id} {event.name}", total=event.robots_total, info=info
            )
        self._progress.update(self._tasks[event.run_id], completed=event.robots_done, info=info)


def log(message: str) -> None:
    """A timestamped line for the operator's log (claims and releases), on stderr."""
    stamp = datetime.now(UTC).isoformat(timespec="milliseconds")
    print(f"{stamp} {message}", file=sys.stderr, flush=True)


def work_runs(
    store: LineageStore,
    queue: RunQueue,
    runs: Sequence[tuple[int, RunConfig]],
    dispatcher: Dispatcher,
    *,
    quiet: bool,
) -> CoordinatorStats:
    """Work claimed ``runs`` to their end under renewed leases; Ctrl-C stops cleanly."""
    lineage = StoreLineage(store, {rid: cfg.evolution.max_modules for rid, cfg in runs})
    states = [(RunState(rid, cfg), cfg.name) for rid, cfg in runs]
    progress = Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[info]}"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=err,
        disable=quiet,
    )
    coordinator = Coordinator(
        lineage, dispatcher, states, ProgressDisplay(progress), lease=LeaseRenewal(queue)
    )
    ids = [rid for rid, _ in runs]
    try:
        with progress, reported():
            stats = coordinator.work()
    except KeyboardInterrupt:
        dispatcher.close()
        queue.release(ids, RunStatus.QUEUED)
        print(
            "interrupted: every finished generation and job result is committed; "
            f"resume with: evogait resume {' '.join(map(str, ids))}",
            file=sys.stderr,
        )
        raise typer.Exit(130) from None
    for rid, error in coordinator.failures.items():
        print(f"error: run {rid} failed: {error}", file=sys.stderr)
    for rid in coordinator.lost:
        log(f"run {rid}: lease lost (cancelled or taken over); stopped working it")
    for rid in ids:
        log(f"{queue.owner} released run {rid}: {store.get_run(rid).status}")
    return stats


def report_overhead(stats: CoordinatorStats) -> None:
    if stats.wall_s > 0:
        share = 100 * stats.overhead_s / stats.wall_s
        err.print(
            f"{stats.jobs} jobs in {stats.wall_s:.1f} s; coordinator busy {share:.1f} % of it"
        )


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
                "attempts": record.attempts,
                "lease_owner": record.lease_owner if record.status is RunStatus.RUNNING else None,
                "error": record.error,
            }
        )
    return rows


def print_summary(rows: Sequence[dict[str, Any]]) -> None:
    table = Table("run", "batch", "name", "status", "generation", "best cm/s", "mean cm/s")
    for row in sorted(rows, key=lambda r: (r["batch"] or "", r["run_id"])):
        generation = "—" if row["generation"] is None else str(row["generation"])
        best, mean = row["max_fitness_m_s"], row["mean_fitness_m_s"]
        table.add_row(
            str(row["run_id"]),
            row["batch"] or "—",
            row["name"],
            row["status"],
            f"{generation}/{row['generations']}",
            "—" if best is None else f"{100 * best:.2f}",
            "—" if mean is None else f"{100 * mean:.2f}",
        )
    Console().print(table)
