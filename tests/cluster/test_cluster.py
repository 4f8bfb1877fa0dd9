"""A real two-node Ray cluster, PostgreSQL and two coordinators; one of each is killed mid-way.

The cluster is started with the deployment's own entry points (deploy/bin/ray-head,
ray-worker, coordinator, migrate), exactly as docker-compose.yml runs them, minus Docker.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import re
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from datetime import datetime
from pathlib import Path

import pytest
from sqlalchemy import create_engine, text

from support.cli import invoke
from support.tiny import TINY_STUDY, lineage, write_tiny_study

REPO = Path(__file__).resolve().parents[2]
BIN = REPO / "deploy" / "bin"
LEASE_S = 6
STUDY = TINY_STUDY.replace("name: tiny", "name: cluster") + "repetitions: 2\n"

pytestmark = [pytest.mark.ray, pytest.mark.postgres]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def environment(**extra: str) -> dict[str, str]:
    path = f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"
    return {**os.environ, "PATH": path, "PYTHONUNBUFFERED": "1", **extra}


def spawn(
    script: str, log: Path, args: tuple[str, ...] = (), **env: str
) -> subprocess.Popen[bytes]:
    """Start an entry point in its own session, so that killing it kills all it started."""
    return subprocess.Popen(
        [str(BIN / script), *args],
        env=environment(**env),
        stdout=log.open("wb"),
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )


def kill(process: subprocess.Popen[bytes]) -> None:
    with contextlib.suppress(ProcessLookupError):
        os.killpg(process.pid, signal.SIGKILL)
    process.wait()


def count(url: str, sql: str) -> int:
    engine = create_engine(url)
    try:
        with engine.connect() as connection:
            return int(connection.execute(text(sql)).scalar_one())
    finally:
        engine.dispose()


def wait_until(condition: Callable[[], bool], what: str, limit_s: float = 180) -> None:
    deadline = time.monotonic() + limit_s
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.2)


def alive_nodes(address: str) -> int:
    done = subprocess.run(
        ["ray", "status", f"--address={address}"],
        env=environment(),
        capture_output=True,
        text=True,
        check=False,
    )
    active = done.stdout.split("Active:")[-1].split("Pending:")[0]
    return len(re.findall(r"node_", active))


@pytest.fixture
def cluster(tmp_path: Path) -> Iterator[tuple[str, subprocess.Popen[bytes]]]:
    """A head and a second node, one CPU each; yields the address and the second node."""
    address = f"127.0.0.1:{free_port()}"
    common = {"RAY_NODE_IP": "127.0.0.1", "RAY_NUM_CPUS": "1"}
    head = spawn("ray-head", tmp_path / "head.log", RAY_PORT=address.split(":")[1], **common)
    nodes = [head]
    try:
        wait_until(lambda: alive_nodes(address) == 1, "the Ray head", 90)
        worker = spawn("ray-worker", tmp_path / "node.log", RAY_HEAD_ADDRESS=address, **common)
        nodes.append(worker)
        wait_until(lambda: alive_nodes(address) == 2, "the second Ray node", 90)
        yield address, worker
    finally:
        for node in reversed(nodes):
            kill(node)


def claim_intervals(
    log: Path, killed_at: datetime | None
) -> dict[int, list[tuple[datetime, datetime]]]:
    """Per run, the (claimed, released) times in a coordinator's log; killed ends at the kill."""
    opened: dict[int, datetime] = {}
    spans: dict[int, list[tuple[datetime, datetime]]] = {}
    for line in log.read_text().splitlines():
        found = re.match(r"(\S+) \S+ (claimed|released) run (\d+)", line)
        if found:
            stamp, what, run_id = datetime.fromisoformat(found[1]), found[2], int(found[3])
            if what == "claimed":
                opened[run_id] = stamp
            else:
                spans.setdefault(run_id, []).append((opened.pop(run_id), stamp))
    for run_id, start in opened.items():
        assert killed_at is not None, f"run {run_id} was never released"
        spans.setdefault(run_id, []).append((start, killed_at))
    return spans


@pytest.mark.parametrize("backend", ["postgresql"])
def test_two_coordinators_one_dies_one_node_dies_every_run_ends_as_if_alone(
    backend: str,
    cluster: tuple[str, subprocess.Popen[bytes]],
    fresh_url: Callable[[], str],
    tmp_path: Path,
) -> None:
    address, second_node = cluster
    url = fresh_url()
    study = write_tiny_study(tmp_path, STUDY)

    migrate = subprocess.run(
        [str(BIN / "migrate")],
        env=environment(EVOGAIT_DATABASE_URL=url),
        capture_output=True,
        text=True,
        check=False,
    )
    assert migrate.returncode == 0, migrate.stderr
    submitted = invoke("submit", str(study), "--db", url)
    assert submitted.exit_code == 0, submitted.stderr
    run_ids = [int(line) for line in submitted.stdout.split()]
    assert len(run_ids) == 4  # 2 modes × 2 repetitions

    args = ("--max-runs", "1", "--lease-seconds", str(LEASE_S), "--poll-seconds", "0.5")
    env = {"EVOGAIT_DATABASE_URL": url, "RAY_HEAD_ADDRESS": address}
    logs = [tmp_path / "coordinator-a.log", tmp_path / "coordinator-b.log"]
    victim = spawn("coordinator", logs[0], args, **env)
    survivor = spawn("coordinator", logs[1], args, **env)
    try:
        # Kill coordinator A once it is well into a run, then the second Ray node.
        wait_until(lambda: "claimed run" in logs[0].read_text(), "coordinator A to claim")
        wait_until(lambda: count(url, "SELECT count(*) FROM robots") >= 8, "robots to be recorded")
        kill(victim)
        killed_at = datetime.now().astimezone()
        recorded = count(url, "SELECT count(*) FROM robots")
        wait_until(
            lambda: count(url, "SELECT count(*) FROM robots") >= recorded + 4,
            "progress after the coordinator died",
        )
        kill(second_node)
        assert survivor.wait(timeout=400) == 0, logs[1].read_text()[-3000:]
    finally:
        kill(victim)
        kill(survivor)

    assert count(url, "SELECT count(*) FROM runs WHERE status = 'finished'") == 4
    assert count(url, "SELECT max(attempts) FROM runs") == 2  # A's run was taken over once

    # No run was ever worked by the two coordinators at the same time.
    spans = [claim_intervals(logs[0], killed_at), claim_intervals(logs[1], None)]
    for run_id in run_ids:
        mine = [(s, e, who) for who, part in enumerate(spans) for s, e in part.get(run_id, [])]
        mine.sort()
        for (_, end, _), (start, _, _) in itertools.pairwise(mine):
            assert start >= end, f"run {run_id} was worked twice at once: {mine}"

    # Each run's lineage equals the same run done alone, in-process, on SQLite.
    alone = tmp_path / "alone.db"
    done = invoke("run", str(study), "--db", f"sqlite:///{alone}", "--dispatcher", "local", "-q")
    assert done.exit_code == 0, done.stderr
    for run_id in run_ids:
        assert lineage(url, run_id) == lineage(alone, run_id), f"run {run_id} differs"
