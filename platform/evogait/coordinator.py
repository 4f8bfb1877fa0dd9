"""The coordinator: works many runs at once over one dispatcher, writing everything to the lineage.

It keeps the dispatcher full across the runs' generation barriers: while one run waits for its
last robots, the jobs of the others run. Each job result is committed as it arrives; when a run's
generation is complete, its survivors, statistics and checkpoint are committed in one
transaction. A run started again from the database skips every robot already recorded, so a
coordinator killed at any instant and restarted ends with exactly the lineage of an
uninterrupted run (SPEC §8).
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

from evogait.core import evolution
from evogait.dispatch.base import Completed, Dispatcher
from evogait.run_state import GenerationSummary, JobResult, Outcome, PlannedRobot, RunState


class Lineage(Protocol):
    """What the coordinator needs of the lineage database (implemented by ``lineage.store``)."""

    def record_result(self, run_id: int, robot: PlannedRobot, result: JobResult) -> None:
        """Commit one robot's job result; a duplicate is a no-op."""

    def recorded_outcomes(
        self, run_id: int, born_generation: int
    ) -> list[tuple[Outcome, float | None]]:
        """Outcomes (and learning deltas) of the robots of a generation recorded so far."""

    def commit_generation(self, run_id: int, summary: GenerationSummary) -> None:
        """Commit population, statistics and checkpoint in one transaction (idempotent)."""

    def latest_checkpoint(self, run_id: int) -> str | None: ...

    def mark_running(self, run_id: int) -> None: ...

    def mark_finished(self, run_id: int) -> None: ...

    def mark_failed(self, run_id: int, error: str) -> None: ...


class LeaseKeeper(Protocol):
    """Keeps the coordinator's claims on its runs alive (the run queue's leases)."""

    @property
    def interval_s(self) -> float:
        """Seconds between renewals."""

    def renew(self, run_ids: Sequence[int]) -> set[int]:
        """Renew the leases; returns the runs still ours (the others must be dropped)."""


@dataclass
class RunProgress:
    """What a progress display shows of one run (speeds in m/s)."""

    run_id: int
    name: str
    generation: int
    generations: int
    done: int
    total: int
    robots_done: int
    robots_total: int
    best: float | None = None
    mean: float | None = None
    finished: bool = False
    failed: str | None = None
    lost: bool = False


ProgressCallback = Callable[[RunProgress], None]


@dataclass
class CoordinatorStats:
    """Where the coordinator's wall time went (seconds)."""

    wall_s: float = 0.0
    waiting_s: float = 0.0  # inside dispatcher.poll, i.e. the jobs' time
    jobs: int = 0
    duplicates: int = 0

    @property
    def overhead_s(self) -> float:
        """Time the coordinator itself was busy: planning, writing, selecting."""
        return self.wall_s - self.waiting_s


@dataclass
class _Live:
    state: RunState
    name: str
    queue: deque[PlannedRobot] = field(default_factory=deque)
    best: float | None = None
    mean: float | None = None
    failed: str | None = None
    lost: bool = False  # its lease was lost (cancelled, or taken over): stop working it

    @property
    def active(self) -> bool:
        return self.failed is None and not self.lost and not self.state.finished


class Coordinator:
    """Works ``runs`` to their end (or failure) with one dispatcher."""

    def __init__(
        self,
        lineage: Lineage,
        dispatcher: Dispatcher,
        runs: Sequence[tuple[RunState, str]],
        progress: ProgressCallback | None = None,
        poll_interval_s: float = 1.0,
        lease: LeaseKeeper | None = None,
    ) -> None:
        self._lineage = lineage
        self._dispatcher = dispatcher
        self._runs = {state.run_id: _Live(state, name) for state, name in runs}
        self._progress = progress
        self._poll_interval_s = poll_interval_s
        self._lease = lease
        self._renewed_at = time.monotonic()
        self.stats = CoordinatorStats()

    # ---------------------------------------------------------------- set-up

    def _start(self, live: _Live) -> None:
        """Restore the last checkpoint, then plan the current generation."""
        state = live.state
        checkpoint = self._lineage.latest_checkpoint(state.run_id)
        if checkpoint is not None:
            state.restore(checkpoint)
        self._lineage.mark_running(state.run_id)
        self._begin_generation(live)

    def _begin_generation(self, live: _Live) -> None:
        state = live.state
        while not state.finished:
            robots = state.plan()
            for outcome, delta in self._lineage.recorded_outcomes(state.run_id, state.generation):
                state.accept_outcome(outcome, delta)
            if state.generation_complete:  # everything was recorded before a restart
                self._close_generation(live)
                continue
            live.queue.extend(r for r in robots if r.robot_id not in state.outcomes)
            self._report(live)
            return
        self._lineage.mark_finished(state.run_id)
        self._report(live)

    def _close_generation(self, live: _Live) -> None:
        summary = live.state.close_generation()
        self._lineage.commit_generation(live.state.run_id, summary)
        live.best, live.mean = summary.max_fitness, summary.mean_fitness

    # ---------------------------------------------------------------- the loop

    def work(self) -> CoordinatorStats:
        """Run until every run has finished or failed; returns timing statistics."""
        started = time.perf_counter()
        try:
            for live in self._runs.values():
                self._start(live)
            while True:
                self._fill()
                if self._dispatcher.in_flight == 0:
                    break
                before = time.perf_counter()
                completed = self._dispatcher.poll(timeout=self._poll_interval_s)
                self.stats.waiting_s += time.perf_counter() - before
                for item in completed:
                    self._handle(item)
                self._keep_leases()
        finally:
            self.stats.wall_s += time.perf_counter() - started
        return self.stats

    def _keep_leases(self) -> None:
        if self._lease is None or time.monotonic() - self._renewed_at < self._lease.interval_s:
            return
        self._renewed_at = time.monotonic()
        active = [rid for rid, live in self._runs.items() if live.active]
        kept = self._lease.renew(active)
        for run_id in active:
            if run_id not in kept:
                live = self._runs[run_id]
                live.lost = True
                live.queue.clear()
                self._report(live)

    def _fill(self) -> None:
        """Submit queued jobs round-robin over the runs, up to the dispatcher's capacity."""
        lives = [live for live in self._runs.values() if live.queue and live.active]
        while lives and self._dispatcher.in_flight < self._dispatcher.capacity:
            for live in list(lives):
                if self._dispatcher.in_flight >= self._dispatcher.capacity:
                    break
                robot = live.queue.popleft()
                self._dispatcher.submit((live.state.run_id, robot.robot_id), live.state.job(robot))
                if not live.queue:
                    lives.remove(live)

    def _handle(self, item: Completed) -> None:
        key: tuple[int, int] = item.key  # type: ignore[assignment]
        run_id, robot_id = key
        live = self._runs[run_id]
        if live.failed is not None or live.lost:
            return
        if item.error is not None or item.result is None:
            self._fail(live, f"robot {robot_id}: {item.error or 'no result'}")
            return
        robot = live.state.planned.get(robot_id)
        if robot is None or robot_id in live.state.outcomes:
            self.stats.duplicates += 1  # a retried task that completed twice
            return
        self._lineage.record_result(run_id, robot, item.result)
        live.state.accept(robot_id, item.result)
        self.stats.jobs += 1
        if live.state.generation_complete:
            self._close_generation(live)
            self._begin_generation(live)
        else:
            self._report(live)

    def _fail(self, live: _Live, error: str) -> None:
        live.failed = error
        live.queue.clear()
        self._lineage.mark_failed(live.state.run_id, error)
        self._report(live)

    def _report(self, live: _Live) -> None:
        if self._progress is None:
            return
        state = live.state
        evo = state.config.evolution
        # The first robot id of a generation is the number of robots born before it.
        born_before = evolution.robot_id(
            state.generation, 0, evo.population_size, evo.offspring_size
        )
        self._progress(
            RunProgress(
                run_id=state.run_id,
                name=live.name,
                generation=min(state.generation, evo.generations),
                generations=evo.generations,
                done=len(state.outcomes),
                total=len(state.planned),
                robots_done=min(evo.robots, born_before + len(state.outcomes)),
                robots_total=evo.robots,
                best=live.best,
                mean=live.mean,
                finished=state.finished,
                failed=live.failed,
                lost=live.lost,
            )
        )

    @property
    def lost(self) -> list[int]:
        """Runs dropped because their lease was lost."""
        return [rid for rid, live in self._runs.items() if live.lost]

    @property
    def failures(self) -> dict[int, str]:
        return {rid: live.failed for rid, live in self._runs.items() if live.failed is not None}
