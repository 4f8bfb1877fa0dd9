"""``evogait genome …`` as a researcher uses it: output forms, determinism and bad input."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from evogait.core.genome import genotype_from_json
from support.cli import invoke

EXAMPLE: dict[str, Any] = {
    "format": "evogait-lsystem/1",
    "rules": {
        "C": ["C", "addf", {"AJ1": [0.5, -0.5, 1.0]}, "movef"],
        "B": ["addl", "B", "moveb"],
        "AJ1": ["addf", "B"],
        "AJ2": [],
    },
}


def write(tmp_path: Path, document: Any, name: str = "g.json") -> str:
    path = tmp_path / name
    path.write_text(document if isinstance(document, str) else json.dumps(document))
    return str(path)


def test_random_is_deterministic_and_one_object_per_line() -> None:
    first = invoke("genome", "random", "--seed", "11", "--count", "3")
    again = invoke("genome", "random", "--seed", "11", "--count", "3")
    other = invoke("genome", "random", "--seed", "12", "--count", "3")
    assert first.exit_code == 0
    assert first.stdout == again.stdout != other.stdout
    lines = first.stdout.splitlines()
    assert len(lines) == 3
    assert all(genotype_from_json(line) for line in lines)


def test_develop_reports_every_part(tmp_path: Path) -> None:
    result = invoke("genome", "develop", write(tmp_path, EXAMPLE))
    assert result.exit_code == 0, result.stderr
    report = json.loads(result.stdout)
    assert set(report) == {"sentence", "body", "cells", "brain", "descriptors"}
    assert report["sentence"][:3] == ["C", "addf", {"AJ1": [0.5, -0.5, 1.0]}]
    assert report["body"]["kind"] == "core"
    assert report["body"]["children"]["front"]["kind"] == "AJ1"
    assert report["cells"][0] == [0, 0, "core"]
    assert report["brain"][0] == {"cell": [1, 0], "kind": "AJ1", "weights": [0.5, -0.5, 1.0]}
    assert list(report["descriptors"]) == [
        "absolute_size",
        "bricks",
        "hinges",
        "width",
        "height",
        "proportion",
        "limbs",
        "coverage",
        "branching",
        "length_of_limbs",
        "symmetry",
    ]
    assert report["descriptors"]["absolute_size"] == len(report["cells"])


def test_develop_reads_stdin() -> None:
    result = invoke("genome", "develop", "-", input=json.dumps(EXAMPLE))
    assert result.exit_code == 0
    assert json.loads(result.stdout)["cells"][0] == [0, 0, "core"]


def test_mutate_and_crossover_print_deterministic_valid_children(tmp_path: Path) -> None:
    a = write(tmp_path, EXAMPLE, "a.json")
    b = write(tmp_path, invoke("genome", "random", "--seed", "5").stdout, "b.json")
    for args in (
        ("genome", "mutate", a, "--seed", "3"),
        ("genome", "crossover", a, b, "--seed", "3"),
    ):
        one, two = invoke(*args), invoke(*args)
        assert one.exit_code == 0, one.stderr
        assert one.stdout == two.stdout
        genotype_from_json(one.stdout)


def bad(rules_patch: dict[str, Any]) -> dict[str, Any]:
    return {"format": "evogait-lsystem/1", "rules": {**EXAMPLE["rules"], **rules_patch}}


@pytest.mark.parametrize(
    ("document", "message"),
    [
        ("{not json", "not JSON"),
        ({**EXAMPLE, "format": "lsystem/0"}, "format"),
        (bad({"B": ["addl", "X"]}), "rules.B[1]: unknown token 'X'"),
        (bad({"AJ1": [{"AJ1": [0.0, 2.0, 0.0]}]}), "rules.AJ1[0]: weight 1 is outside [-1, 1]"),
        (bad({"AJ1": [{"AJ1": [0.0, "a", 0.0]}]}), "rules.AJ1[0]: weight 1 is not a number"),
        (bad({"AJ1": [{"AJ1": [0.0, 0.5]}]}), "rules.AJ1[0]: a hinge needs"),
        (bad({"AJ2": ["AJ2"]}), "rules.AJ2[0]"),
        ({"format": "evogait-lsystem/1", "rules": {"C": ["C"], "B": [], "AJ1": []}}, "AJ2"),
        (bad({"C": ["addf", "B"]}), 'rules.C: the C rule must start with "C"'),
        (bad({"B": ["C"]}), "rules.B[0]"),
    ],
)
def test_bad_genotypes_get_one_line_naming_the_place(
    tmp_path: Path, document: Any, message: str
) -> None:
    path = write(tmp_path, document)
    result = invoke("genome", "develop", path)
    assert result.exit_code == 2
    assert result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert path in lines[0] and message in lines[0]
    assert "Traceback" not in result.stderr


def test_missing_file_is_named(tmp_path: Path) -> None:
    missing = str(tmp_path / "nope.json")
    result = invoke("genome", "mutate", missing, "--seed", "1")
    assert result.exit_code == 2
    assert missing in result.stderr and len(result.stderr.strip().splitlines()) == 1


def test_the_installed_command_exits_2_without_a_traceback(tmp_path: Path) -> None:
    import subprocess
    import sys

    path = write(tmp_path, bad({"B": ["addl", "X"]}))
    done = subprocess.run(
        [sys.executable, "-m", "evogait", "genome", "develop", path],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 2
    assert done.stderr.strip() == f"error: {path}: rules.B[1]: unknown token 'X'"
