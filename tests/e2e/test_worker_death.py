"""A Ray worker killed inside a job: the job is retried and its result is written once."""

from __future__ import annotations

import functools
from pathlib import Path

import pytest

from evogait.config import load_study
from evogait.coordinator import Coordinator
from evogait.dispatch import LocalDispatcher
from evogait.lineage import LineageStore
from evogait.recording import StoreLineage
from evogait.run_state import RunState
from evogait_worker.execute import execute
from support import jobs
from support.tiny import lineage, rows, write_tiny_study


def work(db: Path, study: Path, dispatcher: object) -> None:
    config = load_study(study).runs()[0]
    with LineageStore.open(f"sqlite:///{db}") as store:
        run_id = store.create_run(
            name=config.name,
            mode=config.mode,
            seed=config.seed,
            config=config.model_dump_json(),
            config_hash=config.config_hash(),
        )
        lineage_ = StoreLineage(store, {run_id: config.evolution.max_modules})
        Coordinator(lineage_, dispatcher, [(RunState(run_id, config), config.name)]).work()  # type: ignore[arg-type]


@pytest.mark.ray
def test_job_retried_after_its_worker_died(ray_runtime: None, tmp_path: Path) -> None:
    from evogait.dispatch.ray_dispatcher import RayDispatcher

    study = write_tiny_study(tmp_path)
    marker = tmp_path / "killed"
    victim = "1:7"  # run 1, robot 7: a child of generation 1
    executor = functools.partial(jobs.execute_but_kill_once, victim=victim, marker=str(marker))
    work(tmp_path / "ray.db", study, RayDispatcher(executor, num_cpus=1, max_retries=2))
    work(tmp_path / "local.db", study, LocalDispatcher(execute))

    assert marker.exists(), "the victim's first attempt should have killed its worker"
    assert rows(tmp_path / "ray.db", "SELECT status FROM runs") == [("finished",)]
    assert rows(
        tmp_path / "ray.db", "SELECT count(*) FROM robots WHERE run_id = 1 AND robot_id = 7"
    ) == [(1,)]
    assert lineage(tmp_path / "ray.db", 1) == lineage(tmp_path / "local.db", 1)
