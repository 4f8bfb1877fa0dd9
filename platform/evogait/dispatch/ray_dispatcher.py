"""Ray dispatcher: one Ray task per robot job, results streamed with ``ray.wait``.

The only module of evogait that imports ray. Local Ray by default (``ray.init`` with this
machine's CPUs, nothing to start by hand); an existing cluster by address or ``RAY_ADDRESS``.
Tasks lost to a dead worker process or node are retried by Ray (``max_retries``); the
coordinator ignores a second completion of the same job.
"""

from __future__ import annotations

import os
from collections.abc import Hashable
from typing import Any

import ray

from evogait.dispatch.base import Completed, Executor


@ray.remote
def _call(execute: Executor, job: Any) -> Any:
    """The Ray task: any picklable executor (a function, a ``functools.partial``) on one job."""
    return execute(job)


class RayDispatcher:
    """Runs each job as a Ray task needing ``num_cpus`` CPUs.

    ``capacity`` bounds the tasks in flight (default: twice the cluster's CPUs divided by the
    CPUs per task, so a worker never idles while the coordinator handles a result).
    """

    def __init__(
        self,
        execute: Executor,
        *,
        address: str | None = None,
        num_cpus: float = 1.0,
        max_retries: int = 3,
        capacity: int | None = None,
        runtime_env: dict[str, Any] | None = None,
    ) -> None:
        if not ray.is_initialized():
            address = address or os.environ.get("RAY_ADDRESS") or None
            options: dict[str, Any] = {"logging_level": "warning", "log_to_driver": False}
            if runtime_env:
                options["runtime_env"] = runtime_env
            if address is None:
                # "local" starts a runtime of our own sized to this machine, even when a
                # `ray start` cluster runs here too (a bare ray.init() would join that one).
                address = "local"
                options.update(num_cpus=os.cpu_count() or 1, include_dashboard=False)
            ray.init(address=address, **options)
        self._execute = execute
        self._remote = _call.options(num_cpus=num_cpus, max_retries=max_retries)
        cluster_cpus = float(ray.cluster_resources().get("CPU", 1.0))
        self._capacity = capacity or max(1, int(2 * cluster_cpus / num_cpus))
        self._pending: dict[ray.ObjectRef[Any], Hashable] = {}

    @property
    def capacity(self) -> int:
        return self._capacity

    @property
    def in_flight(self) -> int:
        return len(self._pending)

    def submit(self, key: Hashable, job: Any) -> None:
        self._pending[self._remote.remote(self._execute, job)] = key

    def poll(self, timeout: float | None = None) -> list[Completed]:
        if not self._pending:
            return []
        ready, _ = ray.wait(list(self._pending), num_returns=1, timeout=timeout)
        if ready:
            # Collect everything else already finished too, without waiting.
            more, _ = ray.wait(list(self._pending), num_returns=len(self._pending), timeout=0)
            ready = list(dict.fromkeys([*ready, *more]))
        done: list[Completed] = []
        for ref in ready:
            key = self._pending.pop(ref)
            try:
                done.append(Completed(key, result=ray.get(ref)))
            except ray.exceptions.RayError as error:
                done.append(Completed(key, error=_one_line(error)))
        return done

    def close(self) -> None:
        for ref in self._pending:
            ray.cancel(ref, force=True)
        self._pending.clear()


def _one_line(error: BaseException) -> str:
    cause = getattr(error, "cause", None)
    text = str(cause if cause is not None else error).strip().splitlines()
    return text[-1] if text else type(error).__name__
