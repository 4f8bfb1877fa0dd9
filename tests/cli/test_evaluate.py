"""``evogait evaluate`` and ``evogait bench``: JSON output, bad input, the bench smoke run."""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

import pytest
from typer.testing import CliRunner, Result

from evogait.cli.app import app
from evogait.core.body import develop
from evogait.references import reference_genotype


def invoke(*args: str) -> Result:
    return CliRunner().invoke(app, list(args))


def reference_file(name: str) -> str:
    return str(resources.files("evogait").joinpath("reference_bodies", f"{name}.json"))


def one_error_line(result: Result, *needles: str) -> None:
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]


def test_evaluate_prints_the_speed_of_the_own_brain() -> None:
    result = invoke("evaluate", reference_file("spider"), "--time", "1", "--threads", "1")
    assert result.exit_code == 0, result.stderr
    report = json.loads(result.stdout)
    assert set(report) == {"valid", "results", "sim_seconds", "wall_seconds", "timestep"}
    assert report["valid"] is True
    assert report["sim_seconds"] == pytest.approx(1.0)
    assert report["timestep"] == 0.005
    (only,) = report["results"]
    assert only["stable"] is True
    assert only["speed_cm_s"] == pytest.approx(only["speed_m_s"] * 100)
    assert only["speed_m_s"] > 0


def test_evaluate_takes_a_list_of_weight_vectors(tmp_path: Path) -> None:
    body = develop(reference_genotype("gecko"))
    own = body.brain_weights().reshape(-1).tolist()
    weights = tmp_path / "w.json"
    weights.write_text(json.dumps([own, [0.0] * len(own), own]))
    result = invoke("evaluate", reference_file("gecko"), "--weights", str(weights), "--time", "1")
    assert result.exit_code == 0, result.stderr
    speeds = [r["speed_m_s"] for r in json.loads(result.stdout)["results"]]
    assert len(speeds) == 3
    assert speeds[0] == speeds[2]  # the same brain, the same speed
    alone = invoke("evaluate", reference_file("gecko"), "--time", "1")
    assert json.loads(alone.stdout)["results"][0]["speed_m_s"] == speeds[0]


def test_an_overlapping_body_is_reported_invalid_with_no_results(tmp_path: Path) -> None:
    rules = {"C": ["C", "addf", "B", "addl", "B", "addl", "B"], "B": [], "AJ1": [], "AJ2": []}
    path = tmp_path / "ring.json"
    path.write_text(json.dumps({"format": "evogait-lsystem/1", "rules": rules}))
    result = invoke("evaluate", str(path), "--time", "1")
    assert result.exit_code == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["valid"] is False and report["results"] == []


@pytest.mark.parametrize(
    ("content", "needles"),
    [
        ("[[0.1, 0.2]]", ["w.json", "weights[0]", "expected 24 numbers"]),
        ("[" + json.dumps([0.0] * 23 + [1.5]) + "]", ["w.json", "weights[0][23]", "outside"]),
        ("[" + json.dumps([0.0] * 23)[:-1] + ", NaN]]", ["w.json", "weights[0][23]", "finite"]),
        ("[[true, 0, 0]]", ["w.json", "weights[0]"]),
        ("{}", ["w.json", "list of weight vectors"]),
        ("not json", ["w.json", "not JSON"]),
    ],
)
def test_bad_weights_get_one_line_naming_the_file_and_entry(
    tmp_path: Path, content: str, needles: list[str]
) -> None:
    weights = tmp_path / "w.json"
    weights.write_text(content)
    result = invoke("evaluate", reference_file("spider"), "--weights", str(weights), "--time", "1")
    one_error_line(result, *needles)


def test_a_file_that_is_not_a_genotype_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "nope.json"
    path.write_text('{"format": "something-else"}')
    one_error_line(invoke("evaluate", str(path)), "nope.json", "format")
    one_error_line(invoke("evaluate", str(tmp_path / "missing.json")), "missing.json")


@pytest.mark.parametrize("value", ["0", "-2", "nan", "inf"])
def test_a_non_positive_time_is_refused(value: str) -> None:
    one_error_line(invoke("evaluate", reference_file("snake"), "--time", value), "--time")


def test_zero_threads_are_refused() -> None:
    one_error_line(invoke("evaluate", reference_file("snake"), "--threads", "0"), "--threads")


def test_bench_quick_smoke_runs_every_reference_body() -> None:
    result = invoke("bench", "--quick", "--json", "--time", "0.2", "--vectors", "2")
    assert result.exit_code == 0, result.stderr
    report = json.loads(result.stdout)
    names = [b["body"] for b in report["bodies"]]
    assert names == ["snake", "spider", "gecko", "large_random"]
    for row in report["bodies"]:
        assert row["vectors"] == 2 and row["steps"] == 40
        for key in ("ceiling_ratio", "scaling", "evaluations_per_s_1", "evaluations_per_s_n"):
            assert row[key] > 0
    assert report["machine"]["cores"] >= 1
    table = invoke("bench", "--quick", "--time", "0.1", "--vectors", "1")
    assert table.exit_code == 0, table.stderr
    assert "ceiling ratio" in table.stdout and "large_random" in table.stdout


def test_bench_refuses_bad_options() -> None:
    one_error_line(invoke("bench", "--time", "0"), "--time")
    one_error_line(invoke("bench", "--vectors", "0"), "--vectors")
