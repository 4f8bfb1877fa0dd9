"""``evogait genome …``: create, develop and vary L-system genotypes."""

from __future__ import annotations

import json
from typing import Annotated, Any

import numpy as np
import typer

from evogait.cli.io import read_genotype
from evogait.core.body import DEFAULT_MAX_MODULES, develop
from evogait.core.descriptors import describe
from evogait.core.genome import (
    crossover,
    genotype_to_json,
    mutate,
    random_genotype,
    rewrite,
    token_to_json,
)

app = typer.Typer(
    help="Create, develop, mutate and recombine L-system genotypes.", no_args_is_help=True
)

SeedOption = Annotated[int, typer.Option("--seed", min=0, help="Seed of the random generator.")]
FileArgument = Annotated[str, typer.Argument(help="A genotype JSON file, or - for stdin.")]


@app.command("random")
def random_command(
    seed: SeedOption,
    count: Annotated[int, typer.Option("--count", min=1, help="How many genotypes.")] = 1,
) -> None:
    """Print COUNT random genotypes, one JSON object per line (same seed, same output)."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        typer.echo(genotype_to_json(random_genotype(rng)))


def development_report(genotype_file: str, max_modules: int) -> dict[str, Any]:
    genotype = read_genotype(genotype_file)
    body = develop(genotype, max_modules)
    return {
        "sentence": [token_to_json(item.token) for item in rewrite(genotype)],
        "body": body.to_tree(),
        "cells": [list(c) for c in body.cells()],
        "brain": body.brain(),
        "descriptors": describe(body).as_dict(),
    }


@app.command("develop")
def develop_command(
    genotype_file: FileArgument,
    max_modules: Annotated[
        int, typer.Option("--max-modules", min=1, help="Body size limit (core included).")
    ] = DEFAULT_MAX_MODULES,
) -> None:
    """Rewrite and decode a genotype: its sentence, body tree, cells, brain and descriptors."""
    typer.echo(json.dumps(development_report(genotype_file, max_modules)))


@app.command("mutate")
def mutate_command(genotype_file: FileArgument, seed: SeedOption) -> None:
    """Print the genotype after one mutation operator chosen uniformly."""
    genotype = read_genotype(genotype_file)
    typer.echo(genotype_to_json(mutate(genotype, np.random.default_rng(seed))))


@app.command("crossover")
def crossover_command(
    first_file: Annotated[str, typer.Argument(help="The first parent's genotype file.")],
    second_file: Annotated[str, typer.Argument(help="The second parent's genotype file.")],
    seed: SeedOption,
) -> None:
    """Print a child taking each rule from a parent chosen uniformly."""
    first = read_genotype(first_file)
    second = read_genotype(second_file)
    typer.echo(genotype_to_json(crossover(first, second, np.random.default_rng(seed))))
