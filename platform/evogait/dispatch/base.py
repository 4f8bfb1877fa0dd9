"""The contract between the coordinator and whatever runs its jobs."""

from __future__ import annotations

from collections.abc import Callable, Hashable
from dataclasses import dataclass
from typing import Any, Protocol

Executor = Callable[[Any], Any]
"""Runs one job (a serialisable job object) and returns its serialisable result."""


@dataclass(frozen=True, slots=True)
class Completed:
    """A finished job: its result, or the one-line error that made it fail for good."""

    key: Hashable
    result: Any | None = None
    error: str | None = None


class Dispatcher(Protocol):
    """Runs jobs somewhere and streams back their results in completion order.

    ``submit`` never blocks on the job itself. ``poll`` waits up to ``timeout`` seconds (None:
    until at least one job is done, if any is in flight) and returns every job finished so far.
    A key is submitted at most once at a time; callers keep at most ``capacity`` jobs in flight.
    """

    @property
    def capacity(self) -> int: ...

    @property
    def in_flight(self) -> int: ...

    def submit(self, key: Hashable, job: Any) -> None: ...

    def poll(self, timeout: float | None = None) -> list[Completed]: ...

    def close(self) -> None: ...
