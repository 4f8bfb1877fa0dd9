"""The documented research queries run on both backends; the benchmark script runs (smoke)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from evogait.lineage import LineageStore
from evogait.lineage.engine import make_engine
from evogait.lineage.queries import run_read_only
from lineage.lineage_helpers import populate

REPO = Path(__file__).resolve().parents[2]
DOC = REPO / "docs" / "lineage.md"
QUERIES = re.findall(r"```sql\n(.*?)```", DOC.read_text(encoding="utf-8"), flags=re.DOTALL)


def test_the_docs_hold_research_queries() -> None:
    assert len(QUERIES) >= 4


@pytest.mark.parametrize("query", QUERIES, ids=[f"query{i}" for i in range(len(QUERIES))])
def test_documented_query_runs(store: LineageStore, database_url: str, query: str) -> None:
    populate(store)
    engine = make_engine(database_url, read_only=True)
    try:
        result = run_read_only(engine, query)
    finally:
        engine.dispose()
    assert result.columns and result.rows


def test_bench_script_smoke(backend: str, request: pytest.FixtureRequest) -> None:
    args = [sys.executable, str(REPO / "scripts" / "bench_lineage.py"), "--smoke"]
    args += ["--backend", backend]
    if backend == "postgresql":
        url = request.getfixturevalue("postgres_url")
        args += ["--postgres-url", url.render_as_string(hide_password=False)]
    done = subprocess.run(args, capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    assert f"| {backend} | 8 | 80 × 6 |" in done.stdout
