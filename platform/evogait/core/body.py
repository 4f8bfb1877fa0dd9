"""Robot bodies: the module tree on a 2D grid, and decoding a sentence into a body and brain.

The core sits at cell (0, 0) facing +x; its left is +y (right-handed, z up). A child sits one cell
from its parent in the direction of the slot it is mounted on and faces away from its parent.
Decoding follows SPEC §2 exactly and is total: any token list gives a valid body.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, Final

import numpy as np
import numpy.typing as npt

from evogait.core.genome import (
    BRICK,
    HINGE_SYMBOLS,
    MOUNT_COMMANDS,
    MOVE_COMMANDS,
    Genotype,
    SentenceToken,
    Weights,
    rewrite,
)

DEFAULT_MAX_MODULES: Final = 50

Cell = tuple[int, int]
Direction = tuple[int, int]


class ModuleKind(StrEnum):
    CORE = "core"
    BRICK = "brick"
    AJ1 = "AJ1"
    AJ2 = "AJ2"

    @property
    def is_hinge(self) -> bool:
        return self in (ModuleKind.AJ1, ModuleKind.AJ2)


class Slot(StrEnum):
    FRONT = "front"
    LEFT = "left"
    RIGHT = "right"
    BACK = "back"


SLOTS_OF: Final[Mapping[ModuleKind, tuple[Slot, ...]]] = {
    ModuleKind.CORE: (Slot.FRONT, Slot.LEFT, Slot.RIGHT, Slot.BACK),
    ModuleKind.BRICK: (Slot.FRONT, Slot.LEFT, Slot.RIGHT),
    ModuleKind.AJ1: (Slot.FRONT,),
    ModuleKind.AJ2: (Slot.FRONT,),
}

_SLOT_OF_COMMAND: Final = {
    "addf": Slot.FRONT,
    "addl": Slot.LEFT,
    "addr": Slot.RIGHT,
    "movef": Slot.FRONT,
    "movel": Slot.LEFT,
    "mover": Slot.RIGHT,
}


def turn(facing: Direction, slot: Slot) -> Direction:
    """The grid direction of ``slot`` for a module facing ``facing`` (left is +90°, z up)."""
    dx, dy = facing
    match slot:
        case Slot.FRONT:
            return (dx, dy)
        case Slot.LEFT:
            return (-dy, dx)
        case Slot.RIGHT:
            return (dy, -dx)
        case Slot.BACK:
            return (-dx, -dy)


@dataclass(frozen=True, slots=True)
class Module:
    """One placed module.

    ``facing`` is the unit grid vector its front points to; ``parent``/``slot`` say where it is
    mounted (``None`` for the core); hinges carry ``weights`` and the ``origin`` (rule symbol,
    position) of the grammar token they were decoded from.
    """

    kind: ModuleKind
    cell: Cell
    facing: Direction
    parent: int | None = None
    slot: Slot | None = None
    weights: Weights | None = None
    origin: tuple[str, int] | None = None


@dataclass(frozen=True)
class Body:
    """A decoded robot: modules in placement order (index 0 is the core) and their children."""

    modules: tuple[Module, ...]
    children: tuple[Mapping[Slot, int], ...]
    _cells: Mapping[Cell, int] = field(repr=False, compare=False, default_factory=dict)

    @property
    def hinge_indices(self) -> list[int]:
        """Module indices of the active hinges in decode order: the order of the brain's CPGs."""
        return [i for i, m in enumerate(self.modules) if m.kind.is_hinge]

    @property
    def num_hinges(self) -> int:
        return len(self.hinge_indices)

    def brain_weights(self) -> npt.NDArray[np.float64]:
        """The inherited brain: shape (n_hinges, 3), rows ``(w_xy, w_yx, w_xo)`` in decode order."""
        rows = [self.modules[i].weights for i in self.hinge_indices]
        return np.asarray(rows, dtype=np.float64).reshape(len(rows), 3)

    def module_at(self, cell: Cell) -> int | None:
        return self._cells.get(cell)

    def count(self, kind: ModuleKind) -> int:
        return sum(1 for m in self.modules if m.kind is kind)

    def to_tree(self, index: int = 0) -> dict[str, Any]:
        """The nested JSON-ready tree ``{"kind", "children": {slot: subtree}}``."""
        module = self.modules[index]
        node: dict[str, Any] = {"kind": str(module.kind)}
        if module.weights is not None:
            node["weights"] = list(module.weights)
        kids = self.children[index]
        slots = [s for s in SLOTS_OF[module.kind] if s in kids]
        if slots:
            node["children"] = {str(s): self.to_tree(kids[s]) for s in slots}
        return node

    def cells(self) -> list[tuple[int, int, str]]:
        """``[x, y, kind]`` for every module, in placement order."""
        return [(m.cell[0], m.cell[1], str(m.kind)) for m in self.modules]

    def brain(self) -> list[dict[str, Any]]:
        """The CPGs in decode order: the hinge's cell, kind and weights."""
        return [
            {
                "cell": list(self.modules[i].cell),
                "kind": str(self.modules[i].kind),
                "weights": list(self.modules[i].weights or ()),
            }
            for i in self.hinge_indices
        ]


class _Builder:
    """Mutable decoding state: the tree so far, the cursor, its stack and the pending mount."""

    def __init__(self, max_modules: int) -> None:
        self.max_modules = max_modules
        self.modules: list[Module] = [Module(ModuleKind.CORE, (0, 0), (1, 0))]
        self.children: list[dict[Slot, int]] = [{}]
        self.occupied: dict[Cell, int] = {(0, 0): 0}
        self.cursor = 0
        self.stack: list[int] = []
        self.pending: Slot | None = None

    def mount_slot(self) -> Slot:
        assert self.pending is not None
        here = self.modules[self.cursor]
        if here.kind.is_hinge:
            return Slot.FRONT  # a hinge has only its front slot, whatever the command says
        kids = self.children[self.cursor]
        sides_full = all(s in kids for s in (Slot.FRONT, Slot.LEFT, Slot.RIGHT))
        if here.kind is ModuleKind.CORE and sides_full and Slot.BACK not in kids:
            return Slot.BACK  # the core's back is reached only once its three sides are full
        return self.pending

    def place(self, item: SentenceToken) -> None:
        if self.pending is None:
            return  # a module symbol with no pending mount is ignored
        if len(self.modules) >= self.max_modules:
            return
        slot = self.mount_slot()
        parent = self.modules[self.cursor]
        if slot in self.children[self.cursor]:
            return
        direction = turn(parent.facing, slot)
        cell = (parent.cell[0] + direction[0], parent.cell[1] + direction[1])
        if cell in self.occupied:
            return
        symbol = item.token.symbol
        kind = ModuleKind.BRICK if symbol == BRICK else ModuleKind(symbol)
        origin = (item.rule, item.position) if kind.is_hinge and item.rule is not None else None
        index = len(self.modules)
        self.modules.append(
            Module(kind, cell, direction, self.cursor, slot, item.token.weights, origin)
        )
        self.children.append({})
        self.children[self.cursor][slot] = index
        self.occupied[cell] = index
        self.pending = None
        self.stack.append(self.cursor)
        self.cursor = index

    def move(self, command: str) -> None:
        if command == "moveb":
            if self.stack:
                self.cursor = self.stack.pop()
            return
        here = self.modules[self.cursor]
        slot = Slot.FRONT if here.kind.is_hinge else _SLOT_OF_COMMAND[command]
        child = self.children[self.cursor].get(slot)
        if child is not None:
            self.stack.append(self.cursor)
            self.cursor = child

    def body(self) -> Body:
        return Body(tuple(self.modules), tuple(dict(c) for c in self.children), dict(self.occupied))


def decode(sentence: Iterable[SentenceToken], max_modules: int = DEFAULT_MAX_MODULES) -> Body:
    """Decode a rewritten sentence into a body, left to right (SPEC §2).

    The core is always placed at (0, 0); a ``C`` token anywhere is the core itself and places
    nothing new. Never raises for any token list.
    """
    builder = _Builder(max_modules)
    for item in sentence:
        symbol = item.token.symbol
        if symbol in MOUNT_COMMANDS:
            builder.pending = _SLOT_OF_COMMAND[symbol]
        elif symbol == BRICK or symbol in HINGE_SYMBOLS:
            builder.place(item)
        elif symbol in MOVE_COMMANDS:
            builder.move(symbol)
    return builder.body()


def develop(genotype: Genotype, max_modules: int = DEFAULT_MAX_MODULES) -> Body:
    """Rewrite the grammar (3 iterations) and decode the sentence into a body."""
    return decode(rewrite(genotype), max_modules)
