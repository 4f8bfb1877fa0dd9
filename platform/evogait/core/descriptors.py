"""Morphological descriptors of a body (SPEC §7): pure functions of the module tree and grid."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Final

from evogait.core.body import Body, ModuleKind

#: The public names, in the order the CLI and the database list them.
DESCRIPTOR_NAMES: Final = (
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
)


@dataclass(frozen=True, slots=True)
class Descriptors:
    """Counts are module numbers; width/height are grid cells; the rest are ratios in [0, 1]."""

    absolute_size: int
    bricks: int
    hinges: int
    width: int
    height: int
    proportion: float
    limbs: float
    coverage: float
    branching: float
    length_of_limbs: float
    symmetry: float

    def as_dict(self) -> dict[str, int | float]:
        return asdict(self)


def max_limbs(size: int) -> int:
    """The practical limit l_max on the number of limbs for a body of ``size`` modules."""
    if size < 6:
        return size - 1
    return 2 * ((size - 6) // 3) + (size - 6) % 3 + 4


def _mirror_ratio(cells: set[tuple[int, int]], axis: int) -> float:
    """Share of off-axis cells whose mirror across the grid axis through the core is occupied.

    ``axis`` 0 mirrors across the core's front axis (y → −y), 1 across its side axis (x → −x).
    """
    off_axis = [c for c in cells if c[1 - axis] != 0]
    if not off_axis:
        return 0.0
    mirrored = sum(1 for x, y in off_axis if ((x, -y) if axis == 0 else (-x, y)) in cells)
    return mirrored / len(off_axis)


def describe(body: Body) -> Descriptors:
    modules = body.modules
    size = len(modules)
    bricks = body.count(ModuleKind.BRICK)
    hinges = sum(1 for m in modules if m.kind.is_hinge)
    xs = [m.cell[0] for m in modules]
    ys = [m.cell[1] for m in modules]
    width = max(xs) - min(xs) + 1
    height = max(ys) - min(ys) + 1
    child_counts = [len(kids) for kids in body.children]

    leaves = sum(1 for i in range(1, size) if child_counts[i] == 0)
    limit = max_limbs(size)
    limbs = leaves / limit if leaves > 0 and limit > 0 else 0.0

    full = sum(
        1
        for m, n in zip(modules, child_counts, strict=True)
        if (m.kind is ModuleKind.BRICK and n == 3) or (m.kind is ModuleKind.CORE and n == 4)
    )
    branching = full / ((size - 2) // 3) if size >= 5 and full > 0 else 0.0

    single = sum(1 for i in range(1, size) if child_counts[i] == 1)
    length_of_limbs = single / (size - 2) if size >= 3 else 0.0

    cells = {m.cell for m in modules}
    symmetry = max(_mirror_ratio(cells, 0), _mirror_ratio(cells, 1))

    return Descriptors(
        absolute_size=size,
        bricks=bricks,
        hinges=hinges,
        width=width,
        height=height,
        proportion=min(width, height) / max(width, height),
        limbs=limbs,
        coverage=size / (width * height),
        branching=branching,
        length_of_limbs=length_of_limbs,
        symmetry=symmetry,
    )
