"""The run queue: runs are rows; coordinators claim them under leases that they keep renewing.

A run is claimable when it is ``queued``, or ``running`` under a lease that has expired (its
coordinator died). Claiming takes the rows with ``SELECT … FOR UPDATE SKIP LOCKED`` on
PostgreSQL, so two coordinators claiming at the same instant get disjoint runs; on SQLite the
claim runs under ``BEGIN IMMEDIATE`` (one writer at a time), and the CLI admits one coordinator
per file. Times are UTC; lease lengths are in seconds.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from datetime import datetime, timedelta
from typing import Final

from sqlalchemy import and_, func, or_, select, update

from evogait.lineage.engine import connection_errors, writer
from evogait.lineage.errors import UnknownRunError
from evogait.lineage.models import RunRow, RunStatus, table_of
from evogait.lineage.store import LineageStore, utc_now

_RUNS: Final = table_of(RunRow)
_OPEN: Final = (RunStatus.QUEUED.value, RunStatus.RUNNING.value)


class RunQueue:
    """Claims, renews and releases runs on behalf of one coordinator, ``owner``."""

    def __init__(
        self,
        store: LineageStore,
        owner: str,
        lease_s: float,
        clock: Callable[[], datetime] = utc_now,
    ) -> None:
        if lease_s <= 0:
            raise ValueError(f"--lease-seconds: must be positive, got {lease_s}")
        self._store = store
        self._engine = writer(store.engine)
        self.owner = owner
        self.lease_s = lease_s
        self._clock = clock

    def _expiry(self, now: datetime) -> datetime:
        return now + timedelta(seconds=self.lease_s)

    def claim(
        self,
        limit: int | None = None,
        *,
        run_ids: Sequence[int] | None = None,
        batch: str | None = None,
        force: bool = False,
    ) -> list[int]:
        """Take up to ``limit`` claimable runs (oldest first), or exactly ``run_ids``.

        ``force`` also takes runs under a live lease: only for a caller that knows no other
        coordinator can be alive (the SQLite file lock). Returns the ids claimed.
        """
        now = self._clock()
        claimable = _RUNS.c.status == RunStatus.QUEUED.value
        expired = and_(
            _RUNS.c.status == RunStatus.RUNNING.value,
            or_(_RUNS.c.lease_expires_at.is_(None), _RUNS.c.lease_expires_at < now),
        )
        condition = _RUNS.c.status.in_(_OPEN) if force else or_(claimable, expired)
        query = select(_RUNS.c.run_id).where(condition).order_by(_RUNS.c.run_id)
        if run_ids is not None:
            query = query.where(_RUNS.c.run_id.in_(list(run_ids)))
        if batch is not None:
            query = query.where(_RUNS.c.batch == batch)
        if limit is not None:
            query = query.limit(limit)
        query = query.with_for_update(skip_locked=True)
        with connection_errors(self._engine.url), self._engine.begin() as connection:
            ids = [int(row.run_id) for row in connection.execute(query)]
            if ids:
                connection.execute(
                    update(_RUNS)
                    .where(_RUNS.c.run_id.in_(ids))
                    .values(
                        status=RunStatus.RUNNING.value,
                        lease_owner=self.owner,
                        lease_heartbeat_at=now,
                        lease_expires_at=self._expiry(now),
                        attempts=_RUNS.c.attempts + 1,
                        started_at=func.coalesce(_RUNS.c.started_at, now),
                        error=None,
                        finished_at=None,
                    )
                )
        return ids

    def renew(self, run_ids: Sequence[int]) -> set[int]:
        """Extend our leases on ``run_ids``; returns those still ours (running under our name).

        A run missing from the answer was cancelled, or taken over after our lease expired:
        the caller must stop working it.
        """
        if not run_ids:
            return set()
        now = self._clock()
        mine = and_(
            _RUNS.c.run_id.in_(list(run_ids)),
            _RUNS.c.lease_owner == self.owner,
            _RUNS.c.status == RunStatus.RUNNING.value,
        )
        with connection_errors(self._engine.url), self._engine.begin() as connection:
            connection.execute(
                update(_RUNS)
                .where(mine)
                .values(lease_heartbeat_at=now, lease_expires_at=self._expiry(now))
            )
            rows = connection.execute(select(_RUNS.c.run_id).where(mine))
            return {int(row.run_id) for row in rows}

    def release(self, run_ids: Sequence[int], status: RunStatus = RunStatus.QUEUED) -> None:
        """Give our runs back: ``queued`` for another coordinator, or a final status."""
        values: dict[str, object] = {
            "status": status.value,
            "lease_owner": None,
            "lease_expires_at": None,
        }
        if status.is_terminal:
            values["finished_at"] = self._clock()
        with connection_errors(self._engine.url), self._engine.begin() as connection:
            connection.execute(
                update(_RUNS)
                .where(
                    _RUNS.c.run_id.in_(list(run_ids)),
                    _RUNS.c.lease_owner == self.owner,
                    _RUNS.c.status == RunStatus.RUNNING.value,
                )
                .values(values)
            )


def cancel_runs(
    store: LineageStore, *, run_ids: Sequence[int] = (), batch: str | None = None
) -> list[int]:
    """Cancel queued or running runs (by id or batch); returns the ids cancelled.

    A coordinator working a cancelled run notices at its next lease renewal and stops.
    """
    engine = writer(store.engine)
    now = utc_now()
    with connection_errors(engine.url), engine.begin() as connection:
        for run_id in run_ids:
            found = connection.execute(select(_RUNS.c.run_id).where(_RUNS.c.run_id == run_id))
            if found.first() is None:
                raise UnknownRunError(f"unknown run {run_id}")
        query = select(_RUNS.c.run_id).where(_RUNS.c.status.in_(_OPEN))
        if run_ids:
            query = query.where(_RUNS.c.run_id.in_(list(run_ids)))
        if batch is not None:
            query = query.where(_RUNS.c.batch == batch)
        ids = [int(row.run_id) for row in connection.execute(query.with_for_update())]
        if ids:
            connection.execute(
                update(_RUNS)
                .where(_RUNS.c.run_id.in_(ids))
                .values(
                    status=RunStatus.CANCELLED.value,
                    lease_owner=None,
                    lease_expires_at=None,
                    finished_at=now,
                )
            )
    return ids
