"""The coordinator over the in-process dispatcher: many runs, restarts, duplicates, failures."""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from typing import Any

import pytest

from evogait.coordinator import Coordinator, RunProgress
from evogait.dispatch import Completed, LocalDispatcher
from evogait.run_state import RunState
from support.fakes import config, fake_result
from support.memory_lineage import MemoryLineage


def lineage_rows(store: MemoryLineage, run_id: int) -> list[tuple[Any, ...]]:
    return sorted(
        (r.robot_id, r.generation, r.genotype, r.parent1_id, r.parent2_id, res.fitness_m_s)
        for (rid, _), (r, res) in store.results.items()
        if rid == run_id
    )


def populations(store: MemoryLineage, run_id: int) -> list[list[tuple[int, int]]]:
    return [s.population for (rid, _), s in sorted(store.generations.items()) if rid == run_id]


def test_several_runs_finish_with_the_same_lineage_as_alone() -> None:
    alone = MemoryLineage()
    Coordinator(alone, LocalDispatcher(fake_result), [(RunState(1, config()), "a")]).work()

    together = MemoryLineage()
    runs = [(RunState(1, config()), "a"), (RunState(2, config("evolution+learning")), "b")]
    seen: list[RunProgress] = []
    Coordinator(together, LocalDispatcher(fake_result, capacity=3), runs, seen.append).work()

    assert together.status == {1: "finished", 2: "finished"}
    assert lineage_rows(together, 1) == lineage_rows(alone, 1)
    assert populations(together, 1) == populations(alone, 1)
    assert len(lineage_rows(together, 2)) == 8 + 4 * 4
    assert seen[-1].finished and {p.run_id for p in seen} == {1, 2}


class CrashAfter(LocalDispatcher):
    """Raises (like a killed process) after ``limit`` completions."""

    def __init__(self, limit: int) -> None:
        super().__init__(fake_result)
        self.left = limit

    def poll(self, timeout: float | None = None) -> list[Completed]:
        if self.left == 0:
            raise KeyboardInterrupt
        self.left -= 1
        return super().poll(timeout)


@pytest.mark.parametrize("crash_after", [0, 3, 8, 9, 13, 20])
def test_restarting_after_a_crash_gives_the_uninterrupted_lineage(crash_after: int) -> None:
    reference = MemoryLineage()
    Coordinator(reference, LocalDispatcher(fake_result), [(RunState(1, config()), "a")]).work()

    store = MemoryLineage()
    with pytest.raises(KeyboardInterrupt):
        Coordinator(store, CrashAfter(crash_after), [(RunState(1, config()), "a")]).work()
    fresh = RunState(1, config())  # a new process knows only the database
    stats = Coordinator(store, LocalDispatcher(fake_result), [(fresh, "a")]).work()
    assert lineage_rows(store, 1) == lineage_rows(reference, 1)
    assert populations(store, 1) == populations(reference, 1)
    assert stats.jobs == len(reference.results) - crash_after  # nothing recorded is redone


class Duplicating(LocalDispatcher):
    """Delivers every completion twice, as a retried task that finished twice would."""

    def poll(self, timeout: float | None = None) -> list[Completed]:
        done = super().poll(timeout)
        return done + done


def test_duplicate_completions_are_ignored() -> None:
    store = MemoryLineage()
    stats = Coordinator(store, Duplicating(fake_result), [(RunState(1, config()), "a")]).work()
    assert stats.jobs == 24 and stats.duplicates == 24
    assert store.writes == 24


def test_a_failing_job_fails_its_run_only() -> None:
    def flaky(job: Any) -> Any:
        if job.job_id == "2:10":
            raise RuntimeError("worker exploded")
        return fake_result(job)

    store = MemoryLineage()
    runs = [(RunState(1, config()), "a"), (RunState(2, config()), "b")]
    coordinator = Coordinator(store, LocalDispatcher(flaky, capacity=4), runs)
    coordinator.work()
    assert store.status[1] == "finished"
    assert store.status[2].startswith("failed: robot 10: RuntimeError: worker exploded")
    assert set(coordinator.failures) == {2}


def test_jobs_in_flight_stay_within_capacity() -> None:
    class Watching(LocalDispatcher):
        peak = 0

        def submit(self, key: Hashable, job: Any) -> None:
            super().submit(key, job)
            Watching.peak = max(Watching.peak, self.in_flight)

    runs = [(RunState(i, config()), str(i)) for i in range(1, 4)]
    Coordinator(MemoryLineage(), Watching(fake_result, capacity=5), runs).work()
    assert Watching.peak == 5


class LosesRunTwo:
    """A lease keeper whose claim on run 2 is taken away at the second renewal."""

    interval_s = 0.0

    def __init__(self) -> None:
        self.renewals = 0

    def renew(self, run_ids: Sequence[int]) -> set[int]:
        self.renewals += 1
        return {r for r in run_ids if r != 2 or self.renewals < 2}


def test_a_run_whose_lease_is_lost_is_dropped_and_not_written_again() -> None:
    store = MemoryLineage()
    runs = [(RunState(1, config()), "a"), (RunState(2, config()), "b")]
    coordinator = Coordinator(
        store, LocalDispatcher(fake_result, capacity=2), runs, lease=LosesRunTwo()
    )
    coordinator.work()
    assert coordinator.lost == [2]
    assert store.status[1] == "finished" and store.status[2] == "running"
    written = [rid for rid, _ in store.results if rid == 2]
    assert 0 < len(written) < 24
