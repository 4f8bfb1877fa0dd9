"""``evogait db``, ``sql``, ``export`` and ``lineage`` through Typer's CliRunner."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner, Result

from evogait.cli.app import app
from evogait.lineage import LineageStore, migrate
from evogait.lineage.engine import make_engine
from evogait.lineage.migrate import head_revision
from evogait.lineage.queries import stream_read_only
from lineage.lineage_helpers import populate
from lineage.test_migrations import newer_scripts

SECRET = "s3cret-pw"


def invoke(*args: str, env: dict[str, str] | None = None) -> Result:
    return CliRunner().invoke(app, list(args), env=env)


def assert_one_line_error(result: Result, *fragments: str) -> None:
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: ")
    assert "Traceback" not in result.output
    assert SECRET not in result.output
    for fragment in fragments:
        assert fragment in lines[0]


@pytest.fixture
def filled(store: LineageStore, database_url: str) -> tuple[str, int]:
    return database_url, populate(store)


def test_db_upgrade_and_current(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'sub' / 'new.db'}"
    missing = invoke("db", "current", "--db", url)
    assert_one_line_error(missing, "no database file", "evogait db upgrade")
    first = invoke("db", "upgrade", "--db", url)
    assert first.exit_code == 0, first.output
    assert f"upgraded from an empty database to {head_revision()}" in first.stdout
    again = invoke("db", "upgrade", "--db", url)
    assert "already at schema revision" in again.stdout
    current = invoke("db", "current", env={"EVOGAIT_DATABASE_URL": url})
    assert current.exit_code == 0 and f"{head_revision()} (head)" in current.stdout


def test_sql_formats(filled: tuple[str, int]) -> None:
    url, run_id = filled
    query = (
        "SELECT robot_id, born_generation, fitness FROM robots"
        f" WHERE run_id = {run_id} ORDER BY robot_id"
    )
    table = invoke("sql", query, "--db", url)
    assert table.exit_code == 0, table.output
    assert "robot_id" in table.stdout and "born_generation" in table.stdout
    as_csv = invoke("sql", query, "--format", "csv", "--db", url)
    rows = list(csv.reader(as_csv.stdout.splitlines()))
    assert rows[0] == ["robot_id", "born_generation", "fitness"]
    assert [r[0] for r in rows[1:]] == ["0", "1", "2", "3", "4", "5"]
    as_json = invoke("sql", query, "--format", "json", "--db", url)
    records = json.loads(as_json.stdout)
    assert [r["robot_id"] for r in records] == [0, 1, 2, 3, 4, 5]
    assert records[4]["born_generation"] == 1
    count = invoke("sql", "SELECT COUNT(*) AS n FROM learning_trials", "--format=json", "--db", url)
    assert json.loads(count.stdout) == [{"n": 101}]


@pytest.mark.parametrize(
    "statement",
    [
        "DELETE FROM runs",
        "UPDATE robots SET fitness = 1",
        "INSERT INTO generations (run_id, generation, finished_at) VALUES (1, 9, '2020-01-01')",
        "CREATE TABLE sneaky (x INTEGER)",
        "DROP TABLE learning_trials",
    ],
)
def test_sql_refuses_writes(filled: tuple[str, int], statement: str) -> None:
    url, run_id = filled
    result = invoke("sql", statement, "--db", url)
    assert_one_line_error(result, "read-only")
    with LineageStore.open(url) as store:
        assert store.get_run(run_id).name == "cli run"
        assert len(store.trials(run_id, 0)) == 25


@pytest.mark.parametrize("statement", ["SELECT 1; DELETE FROM runs", "COMMIT; DELETE FROM runs"])
def test_sql_refuses_a_second_statement(filled: tuple[str, int], statement: str) -> None:
    url, run_id = filled
    result = invoke("sql", statement, "--db", url)
    assert_one_line_error(result)
    with LineageStore.open(url) as store:
        assert [r.run_id for r in store.list_runs()] == [run_id]


def test_sql_bad_statement_is_one_line(filled: tuple[str, int]) -> None:
    url, _ = filled
    assert_one_line_error(invoke("sql", "SELEKT nonsense", "--db", url), "sql:")
    assert_one_line_error(invoke("sql", "SELECT * FROM no_such_table", "--db", url), "sql:")


@pytest.mark.parametrize(
    ("url", "fragment"),
    [
        (f"postgresql+psycopg://nobody:{SECRET}@127.0.0.1:5432/test", "nobody:***@"),
        (f"postgresql+psycopg://postgres:{SECRET}@127.0.0.1:1/test", ":***@127.0.0.1:1"),
        (f"postgresql://postgres:{SECRET}@127.0.0.1:notaport/test", "malformed database URL"),
        (f"mysql://root:{SECRET}@localhost/evogait", "unsupported backend"),
        ("not a url at all", "malformed database URL"),
    ],
)
def test_bad_databases_get_one_masked_line(url: str, fragment: str) -> None:
    for command in (["sql", "SELECT 1"], ["db", "upgrade"], ["db", "current"]):
        assert_one_line_error(invoke(*command, "--db", url), fragment)
    from_env = invoke("lineage", "3", env={"EVOGAIT_DATABASE_URL": url})
    assert_one_line_error(from_env, fragment)


@pytest.mark.postgres
def test_bad_credentials_on_the_real_server(postgres_url: object) -> None:
    """The server answers (it is up), but the role does not exist: a masked one-liner."""
    url = f"postgresql+psycopg://no_such_role:{SECRET}@127.0.0.1:5432/test"
    assert_one_line_error(invoke("sql", "SELECT 1", "--db", url), "no_such_role", "***")


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_export_writes_one_file_per_public_table(
    filled: tuple[str, int], tmp_path: Path, fmt: str
) -> None:
    url, run_id = filled
    out = tmp_path / "export"
    result = invoke("export", "--run", str(run_id), "--format", fmt, "--out", str(out), "--db", url)
    assert result.exit_code == 0, result.output
    expected = {"runs": 1, "robots": 6, "population": 8, "learning_trials": 101, "generations": 2}
    files = {p.stem: p for p in out.iterdir()}
    assert set(files) == set(expected)
    for name, count in expected.items():
        if fmt == "csv":
            with files[name].open(newline="") as handle:
                rows = list(csv.DictReader(handle))
        else:
            rows = pq.read_table(files[name]).to_pylist()
        assert len(rows) == count, name
        if name == "robots":
            nan_robot = next(r for r in rows if int(r["robot_id"]) == 5)
            assert math.isnan(float(nan_robot["inherited_speed"]))
            assert json.loads(nan_robot["genotype"])["format"]
        if name == "learning_trials":
            assert {int(r["run_id"]) for r in rows} == {run_id}
    if fmt == "parquet":
        schema = pq.read_schema(files["robots"])
        assert str(schema.field("fitness").type) == "double"
        assert str(schema.field("valid").type) == "bool"
        assert str(schema.field("robot_id").type) == "int64"


def test_export_unknown_run(filled: tuple[str, int], tmp_path: Path) -> None:
    url, _ = filled
    result = invoke("export", "--run", "999", "--out", str(tmp_path / "x"), "--db", url)
    assert_one_line_error(result, "unknown run 999")


def test_lineage_tree_and_json(filled: tuple[str, int]) -> None:
    url, run_id = filled
    tree = invoke("lineage", "5", "--db", url)
    assert tree.exit_code == 0, tree.output
    assert f"run {run_id} · robot 5" in tree.stdout
    for robot in ("robot 4", "robot 0", "robot 1"):
        assert robot in tree.stdout
    assert "robot 1 (shown above)" in tree.stdout  # 1 is a parent of both 5 and 4
    assert "robot 2" not in tree.stdout and "robot 3" not in tree.stdout
    as_json = json.loads(invoke("lineage", "5", "--json", "--run", str(run_id), "--db", url).stdout)
    assert [a["robot_id"] for a in as_json["ancestors"]] == [5, 4, 1, 0]
    assert as_json["ancestors"][0]["inherited_speed"] == "NaN"
    assert (as_json["ancestors"][1]["parent1_id"], as_json["ancestors"][1]["parent2_id"]) == (0, 1)


def test_lineage_errors(filled: tuple[str, int]) -> None:
    url, run_id = filled
    assert_one_line_error(invoke("lineage", "77", "--db", url), "no run has such a robot")
    assert_one_line_error(invoke("lineage", "77", "--run", str(run_id), "--db", url), "no robot 77")
    assert_one_line_error(invoke("lineage", "1", "--run", "999", "--db", url), "unknown run 999")
    with LineageStore.open(url) as store:
        second = populate(store)
    ambiguous = invoke("lineage", "5", "--db", url)
    assert_one_line_error(ambiguous, f"runs {run_id}, {second}", "--run")
    assert invoke("lineage", "5", "--run", str(second), "--db", url).exit_code == 0


def test_out_of_date_database_is_refused_until_upgraded(
    fresh_url: Callable[[], str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """As if a newer evogait (one more migration) met this database: refused, then upgraded."""
    url = fresh_url()  # its own database: this test migrates it past this evogait's head
    with LineageStore.open(url) as store:
        run_id = populate(store)
    old_head = head_revision()
    scripts = newer_scripts(tmp_path)
    monkeypatch.setattr(migrate, "migrations_dir", lambda: scripts)
    refused = invoke("lineage", "5", "--run", str(run_id), "--db", url)
    assert_one_line_error(refused, "needs '9999'", "run `evogait db upgrade`")
    current = invoke("db", "current", "--db", url)
    assert current.exit_code == 0 and "head is 9999: run `evogait db upgrade`" in current.stdout
    upgraded = invoke("db", "upgrade", "--db", url)
    assert upgraded.exit_code == 0 and f"upgraded from {old_head} to 9999" in upgraded.stdout
    assert invoke("lineage", "5", "--run", str(run_id), "--db", url).exit_code == 0


def test_db_commands_on_a_fresh_database(fresh_url: Callable[[], str]) -> None:
    url = fresh_url()
    if url.startswith("sqlite"):
        # A read-only look needs the file to exist: an empty one, as `touch` would leave.
        Path(url.removeprefix("sqlite:///")).touch()
    before = invoke("db", "current", "--db", url)
    assert before.exit_code == 0, before.output
    assert "no evogait schema" in before.stdout and "run `evogait db upgrade`" in before.stdout
    assert_one_line_error(invoke("lineage", "1", "--db", url), "no evogait schema")
    assert invoke("db", "upgrade", "--db", url).exit_code == 0
    after = invoke("db", "current", "--db", url)
    assert f"schema revision {head_revision()} (head)" in after.stdout


def test_sql_rows_are_streamed_in_batches(filled: tuple[str, int]) -> None:
    url, _ = filled
    engine = make_engine(url, read_only=True)
    try:
        query = "SELECT robot_id, trial FROM learning_trials ORDER BY robot_id, trial"
        with stream_read_only(engine, query, batch_rows=7) as stream:
            assert stream.columns == ("robot_id", "trial")
            sizes = [len(batch) for batch in stream.batches]
        assert sum(sizes) == 101 and max(sizes) == 7 and len(sizes) == 15
        with stream_read_only(engine, "SELECT 1 AS one WHERE 1 = 0") as stream:
            assert stream.columns == ("one",) and list(stream.batches) == []
    finally:
        engine.dispose()
    empty = invoke(
        "sql", "SELECT run_id FROM runs WHERE run_id < 0", "--format", "json", "--db", url
    )
    assert json.loads(empty.stdout) == []
