"""Reading the CLI's input files (``-`` is standard input)."""

from __future__ import annotations

import sys
from pathlib import Path

from evogait.cli.errors import reported
from evogait.core.genome import Genotype, genotype_from_json


def source_name(path: str) -> str:
    return "<stdin>" if path == "-" else path


def read_text(path: str) -> str:
    if path == "-":
        return sys.stdin.read()
    with reported(path):
        return Path(path).read_text(encoding="utf-8")


def read_genotype(path: str) -> Genotype:
    """Load and validate one genotype document; a bad one exits with a line naming the file."""
    text = read_text(path)
    with reported(source_name(path)):
        return genotype_from_json(text)
