"""Both dispatchers honour one contract: every job completes once, errors are reported."""

from __future__ import annotations

from pathlib import Path

import pytest

from evogait.dispatch import Completed, Dispatcher, Executor, LocalDispatcher
from support import jobs


def drain(dispatcher: Dispatcher) -> list[Completed]:
    done: list[Completed] = []
    while dispatcher.in_flight:
        done.extend(dispatcher.poll(timeout=60))
    return done


def make(kind: str, execute: Executor) -> Dispatcher:
    if kind == "local":
        return LocalDispatcher(execute)
    from evogait.dispatch.ray_dispatcher import RayDispatcher

    return RayDispatcher(execute, num_cpus=1, max_retries=2)


KINDS = ["local", pytest.param("ray", marks=pytest.mark.ray)]


@pytest.fixture(params=KINDS)
def kind(request: pytest.FixtureRequest) -> str:
    if request.param == "ray":
        request.getfixturevalue("ray_runtime")
    return str(request.param)


def test_every_job_completes_once_with_its_key(kind: str) -> None:
    dispatcher = make(kind, jobs.double)
    for k in range(6):
        dispatcher.submit(("run", k), {"value": k})
    done = drain(dispatcher)
    assert sorted((c.key, c.result) for c in done) == [(("run", k), 2 * k) for k in range(6)]
    assert all(c.error is None for c in done)
    assert dispatcher.poll(timeout=0) == []


def test_a_failing_job_is_reported_not_raised(kind: str) -> None:
    dispatcher = make(kind, jobs.fail)
    dispatcher.submit("k", {"value": 3})
    (done,) = drain(dispatcher)
    assert done.key == "k" and done.result is None
    assert done.error is not None and "bad job 3" in done.error


@pytest.mark.ray
def test_a_job_whose_worker_dies_is_retried_and_completes_once(
    ray_runtime: None, tmp_path: Path
) -> None:
    from evogait.dispatch.ray_dispatcher import RayDispatcher

    dispatcher = RayDispatcher(jobs.die_once, num_cpus=1, max_retries=2)
    marker = tmp_path / "attempted"
    dispatcher.submit("robot-7", {"value": 21, "marker": str(marker)})
    done = drain(dispatcher)
    assert marker.exists(), "the first attempt should have killed its worker"
    assert done == [Completed("robot-7", result=42)]
