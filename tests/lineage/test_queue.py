"""The run queue on both backends: claims, leases, expiry, release, cancellation, races."""

from __future__ import annotations

import threading
from collections.abc import Callable
from datetime import UTC, datetime, timedelta

import pytest

from evogait.lineage import LineageStore, RunStatus, UnknownRunError
from evogait.lineage.queue import RunQueue, cancel_runs


class Clock:
    def __init__(self) -> None:
        self.now = datetime(2026, 12, 1, 12, 0, tzinfo=UTC)

    def __call__(self) -> datetime:
        return self.now

    def advance(self, seconds: float) -> None:
        self.now += timedelta(seconds=seconds)


def queue_runs(store: LineageStore, count: int, batch: str = "b") -> list[int]:
    return [
        store.create_run(
            name=f"r{i}", mode="evolution", seed=i, config="{}", config_hash="h", batch=batch
        )
        for i in range(count)
    ]


def test_claims_take_queued_runs_oldest_first_and_never_twice(store: LineageStore) -> None:
    ids = queue_runs(store, 5)
    clock = Clock()
    a, b = RunQueue(store, "a", 60, clock), RunQueue(store, "b", 60, clock)
    assert a.claim(2) == ids[:2]
    assert b.claim(10) == ids[2:]
    assert a.claim(10) == [] and b.claim(10) == []
    record = store.get_run(ids[0])
    assert (record.status, record.lease_owner, record.attempts) == (RunStatus.RUNNING, "a", 1)
    assert record.lease_expires_at == clock.now + timedelta(seconds=60)


def test_an_expired_lease_is_claimed_again_and_the_old_owner_loses_it(store: LineageStore) -> None:
    (run_id,) = queue_runs(store, 1)
    clock = Clock()
    dead, alive = RunQueue(store, "dead", 30, clock), RunQueue(store, "alive", 30, clock)
    assert dead.claim(1) == [run_id]
    clock.advance(29)
    assert alive.claim(1) == []  # the lease is still live
    clock.advance(2)
    assert alive.claim(1) == [run_id]
    assert store.get_run(run_id).attempts == 2
    assert dead.renew([run_id]) == set()
    assert alive.renew([run_id]) == {run_id}


def test_renewal_keeps_a_lease_alive(store: LineageStore) -> None:
    (run_id,) = queue_runs(store, 1)
    clock = Clock()
    owner, other = RunQueue(store, "o", 30, clock), RunQueue(store, "x", 30, clock)
    owner.claim(1)
    for _ in range(5):
        clock.advance(20)
        assert owner.renew([run_id]) == {run_id}
        assert other.claim(1) == []


def test_force_takes_a_live_lease(store: LineageStore) -> None:
    (run_id,) = queue_runs(store, 1)
    RunQueue(store, "old", 600).claim(1)
    assert RunQueue(store, "new", 600).claim(run_ids=[run_id]) == []
    assert RunQueue(store, "new", 600).claim(run_ids=[run_id], force=True) == [run_id]


def test_release_puts_a_run_back_in_the_queue(store: LineageStore) -> None:
    (run_id,) = queue_runs(store, 1)
    first = RunQueue(store, "first", 600)
    first.claim(1)
    first.release([run_id])
    assert store.get_run(run_id).status is RunStatus.QUEUED
    assert RunQueue(store, "second", 600).claim(1) == [run_id]


def test_cancel_by_id_and_by_batch(store: LineageStore) -> None:
    ids = queue_runs(store, 2, "one") + queue_runs(store, 2, "two")
    worker = RunQueue(store, "w", 600)
    worker.claim(run_ids=[ids[0]])
    assert cancel_runs(store, run_ids=[ids[0]]) == [ids[0]]
    assert worker.renew([ids[0]]) == set()  # the coordinator stops at its next renewal
    assert cancel_runs(store, batch="two") == ids[2:]
    assert [r.status for r in store.list_runs()] == [
        RunStatus.CANCELLED,
        RunStatus.QUEUED,
        RunStatus.CANCELLED,
        RunStatus.CANCELLED,
    ]
    with pytest.raises(UnknownRunError):
        cancel_runs(store, run_ids=[999])
    assert worker.claim(10, batch="two") == []
    assert worker.claim(10, batch="one") == [ids[1]]


@pytest.mark.parametrize("backend", [pytest.param("postgresql", marks=pytest.mark.postgres)])
def test_concurrent_claims_on_postgresql_are_disjoint(
    backend: str, fresh_url: Callable[[], str]
) -> None:
    url = fresh_url()
    with LineageStore.open(url) as setup:
        ids = queue_runs(setup, 40)
    stores = [LineageStore.open(url) for _ in range(4)]
    claimed: list[list[int]] = [[] for _ in stores]
    barrier = threading.Barrier(len(stores))

    def claim(index: int) -> None:
        queue = RunQueue(stores[index], f"c{index}", 600)
        barrier.wait()
        while batch := queue.claim(3):
            claimed[index].extend(batch)

    threads = [threading.Thread(target=claim, args=(i,)) for i in range(len(stores))]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    for opened in stores:
        opened.close()
    everything = [run_id for part in claimed for run_id in part]
    assert sorted(everything) == ids  # every run claimed exactly once, by one coordinator
