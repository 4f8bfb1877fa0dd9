"""In-process dispatcher: runs each job in the calling process, for tests and debugging."""

from __future__ import annotations

import traceback
from collections import deque
from collections.abc import Hashable
from typing import Any

from evogait.dispatch.base import Completed, Executor


class LocalDispatcher:
    """Runs jobs one at a time, in submission order, when results are polled."""

    def __init__(self, execute: Executor, capacity: int = 1) -> None:
        self._execute = execute
        self._capacity = capacity
        self._queue: deque[tuple[Hashable, Any]] = deque()

    @property
    def capacity(self) -> int:
        return self._capacity

    @property
    def in_flight(self) -> int:
        return len(self._queue)

    def submit(self, key: Hashable, job: Any) -> None:
        self._queue.append((key, job))

    def poll(self, timeout: float | None = None) -> list[Completed]:
        if not self._queue:
            return []
        key, job = self._queue.popleft()
        try:
            return [Completed(key, result=self._execute(job))]
        except Exception as error:  # a failing job is reported, not raised, as on Ray
            last = traceback.format_exception_only(error)[-1].strip()
            return [Completed(key, error=last)]

    def close(self) -> None:
        self._queue.clear()
