"""``evogait learn``: the JSON summary, the trials CSV, the progress bar and one-line errors."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
from typer.testing import CliRunner, Result

from evogait.cli.app import app

SNAKE = str(Path(__file__).resolve().parents[2] / "platform/evogait/reference_bodies/snake.json")
KEYS = {
    "inherited_speed_m_s",
    "learned_speed_m_s",
    "learning_delta_m_s",
    "evaluations",
    "best_weights",
    "wall_seconds",
}


def learn(*args: str) -> Result:
    return CliRunner().invoke(app, ["learn", *args])


def test_learn_prints_the_summary_and_writes_every_trial(tmp_path: Path) -> None:
    trials = tmp_path / "trials.csv"
    result = learn(
        SNAKE,
        "--seed",
        "4",
        "--time",
        "1",
        "--generations",
        "2",
        "--threads",
        "2",
        "--trials",
        str(trials),
    )
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert set(summary) >= KEYS and summary["valid"] is True
    assert summary["evaluations"] == 25 + 25
    assert len(summary["best_weights"]) == 27  # the snake's 9 hinges
    delta = summary["learned_speed_m_s"] - summary["inherited_speed_m_s"]
    assert summary["learning_delta_m_s"] == pytest.approx(delta)
    assert summary["learning_delta_m_s"] >= 0.0 and summary["wall_seconds"] > 0.0
    assert "generations" in result.stderr  # the progress bar is on stderr, not in the JSON
    with trials.open(encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 50
    assert [int(r["generation"]) for r in rows] == [0] * 25 + [1] * 25
    assert rows[0]["predicted_speed_m_s"] == "" and rows[30]["predicted_speed_m_s"] != ""
    assert float(rows[0]["speed_m_s"]) == summary["inherited_speed_m_s"]
    assert max(float(r["speed_m_s"]) for r in rows) == summary["learned_speed_m_s"]
    best = max(rows, key=lambda r: float(r["speed_m_s"]))
    assert [float(best[f"w{i}"]) for i in range(27)] == summary["best_weights"]


def test_same_seed_same_output() -> None:
    args = (SNAKE, "--seed", "9", "--time", "0.5", "--generations", "2")
    first, second = json.loads(learn(*args).stdout), json.loads(learn(*args).stdout)
    first.pop("wall_seconds"), second.pop("wall_seconds")
    assert first == second


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--seed", "1", "--time", "0"], "error: --time: "),
        (["--seed", "1", "--time", "nan"], "error: --time: "),
        (["--seed", "1", "--generations", "0"], "error: --generations: "),
    ],
)
def test_bad_options_get_one_line_naming_the_option(args: list[str], message: str) -> None:
    result = learn(SNAKE, *args)
    assert result.exit_code == 2
    assert result.stderr.startswith(message) and result.stderr.count("\n") == 1


def test_a_bad_file_gets_one_line_naming_it(tmp_path: Path) -> None:
    missing = learn(str(tmp_path / "none.json"), "--seed", "1")
    assert missing.exit_code == 2 and "none.json" in missing.stderr
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "evogait-lsystem/1", "rules": {}}', encoding="utf-8")
    result = learn(str(bad), "--seed", "1")
    assert result.exit_code == 2
    assert result.stderr.startswith(f"error: {bad}: ") and result.stderr.count("\n") == 1
