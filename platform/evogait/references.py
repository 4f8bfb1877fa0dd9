"""The reference bodies shipped with the package (``evogait/reference_bodies/*.json``).

Hand-written genotypes (snake, spider, gecko) and one large random one, used by the tests, the
time-step convergence study and ``evogait bench``. Every file is a genotype in the versioned JSON
form of :func:`evogait.core.genome.genotype_to_json`.
"""

from __future__ import annotations

from importlib import resources
from typing import Final

from evogait.core.genome import Genotype, genotype_from_json

#: The reference bodies, smallest first: a 9-hinge snake, a four-legged spider with two hinges
#: per leg, a gecko with a spine, four legs and a tail, and a 31-module random body.
REFERENCE_BODIES: Final = ("snake", "spider", "gecko", "large_random")


def reference_genotype(name: str) -> Genotype:
    """The genotype of reference body ``name`` (one of :data:`REFERENCE_BODIES`)."""
    if name not in REFERENCE_BODIES:
        raise ValueError(f"unknown reference body {name!r}; known: {', '.join(REFERENCE_BODIES)}")
    path = resources.files("evogait").joinpath("reference_bodies", f"{name}.json")
    return genotype_from_json(path.read_text(encoding="utf-8"))
