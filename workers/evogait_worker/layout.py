"""The rest geometry of a body: every module's boxes, its rigid group and its hinge joints.

At rest every module lies flat and faces one of the four grid directions, and an ``AJ2`` is only
rolled by 90° about its limb axis, so every box is aligned with the world axes: a box is a centre
and three half extents, no rotation. That keeps the MuJoCo model free of quaternions and makes
the rest-overlap test an exact interval test.

Positions follow the physical attachment chain of the catalogue (SPEC §1), not the grid: a child's
back face touches the parent's slot face, so a hinge (0.084 m) is longer than a brick (0.063 m)
and limbs of different kinds can meet although their grid cells differ.

Coordinates are metres, in the world frame at rest before the body is lifted: the core's centre is
the origin and every module's mid-plane is z = 0.

A rigid group is everything between hinges (SPEC §4): group 0 holds the core; every hinge starts a
new group with its servo side and what hangs on it; its frame stays in the parent's group.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np
import numpy.typing as npt

from evogait.core.body import Body, ModuleKind, turn
from evogait.core.catalogue import BRICK, CORE, HINGE, BoxModule

Vector = npt.NDArray[np.float64]

#: Two boxes overlap at rest when they interpenetrate by more than this on all three axes (m):
#: faces that merely touch (adjacent modules, rounding of sums of offsets) are not an overlap.
OVERLAP_TOLERANCE_M: Final = 1e-6


@dataclass(frozen=True, slots=True)
class Box:
    """One collision box at rest: the module it belongs to, its part, its rigid group.

    ``center`` (3,) and ``half`` (3,) are in metres, world frame, before lifting; ``mass`` in kg.
    """

    module: int
    part: str
    group: int
    center: Vector
    half: Vector
    mass: float


@dataclass(frozen=True, slots=True)
class Hinge:
    """The joint of one active hinge: ``anchor`` (3,) point and unit ``axis`` (3,), world frame.

    ``module`` is the hinge's module index; ``group`` the rigid group it moves (its servo side),
    whose parent group is ``parent_group``.
    """

    module: int
    group: int
    parent_group: int
    anchor: Vector
    axis: Vector


@dataclass(frozen=True, slots=True)
class Layout:
    """All boxes and hinge joints of a body at rest; hinges are in decode (brain) order.

    ``group_parent[g]`` is the group that group g hangs from (−1 for group 0).
    """

    boxes: tuple[Box, ...]
    hinges: tuple[Hinge, ...]
    group_parent: tuple[int, ...]

    def lowest_z(self) -> float:
        """The lowest point of the body at rest (m, relative to the mid-plane)."""
        return float(min(b.center[2] - b.half[2] for b in self.boxes))


def _vec(direction: tuple[int, int]) -> Vector:
    return np.array([direction[0], direction[1], 0.0])


def _half_extents(size: tuple[float, float, float], facing: Vector, rolled: bool) -> Vector:
    """World half extents of a module-frame box (x along the facing, y to its left, z up).

    ``rolled`` turns it 90° about its limb axis (an ``AJ2``): its width and height swap.
    """
    along, across, up = size
    if rolled:
        across, up = up, across
    if abs(facing[0]) > 0.5:
        return np.array([along, across, up]) / 2.0
    return np.array([across, along, up]) / 2.0


def rest_layout(body: Body) -> Layout:
    """Place every module of ``body`` at rest and split it into rigid groups."""
    boxes: list[Box] = []
    hinges: list[Hinge] = []
    group_parent: list[int] = [-1]
    group_of: dict[int, int] = {}  # module → the group its children are fixed to
    attach: dict[int, Vector] = {0: np.zeros(3)}  # module → the point its back face touches

    def add_box(
        module: int, part: str, group: int, centre: Vector, half: Vector, mass: float
    ) -> None:
        boxes.append(Box(module, part, group, centre, half, mass))

    for index, module in enumerate(body.modules):
        facing = _vec(module.facing)
        parent_group = 0 if module.parent is None else group_of[module.parent]
        start = attach[index]
        rolled = module.kind is ModuleKind.AJ2
        if module.kind is ModuleKind.CORE or module.kind is ModuleKind.BRICK:
            spec: BoxModule = CORE if module.kind is ModuleKind.CORE else BRICK
            # The core is centred on the origin; a brick's back face touches its slot.
            centre = start if module.parent is None else start + facing * spec.size[0] / 2.0
            add_box(
                index,
                str(module.kind),
                parent_group,
                centre,
                _half_extents(spec.size, facing, rolled),
                spec.mass,
            )
            group_of[index] = parent_group
            for slot, child in body.children[index].items():
                direction = _vec(turn(module.facing, slot))
                reach = spec.size[0] / 2.0  # the core and bricks are square in the plane
                attach[child] = centre + direction * reach
            continue
        # An active hinge: frame on the parent's side; servo, plate and children on its own.
        group = len(group_parent)
        group_parent.append(parent_group)
        frame_centre = start + facing * HINGE.frame_size[0] / 2.0
        pivot = start + facing * (HINGE.frame_offset / 2.0 + HINGE.joint_offset)
        servo_centre = start + facing * (HINGE.frame_offset / 2.0 + HINGE.servo_offset)
        plate_centre = servo_centre + facing * (HINGE.servo_size[0] + HINGE.plate_size[0]) / 2.0
        add_box(
            index,
            "frame",
            parent_group,
            frame_centre,
            _half_extents(HINGE.frame_size, facing, rolled),
            HINGE.frame_mass,
        )
        add_box(
            index,
            "servo",
            group,
            servo_centre,
            _half_extents(HINGE.servo_size, facing, rolled),
            HINGE.servo_mass,
        )
        add_box(
            index,
            "plate",
            group,
            plate_centre,
            _half_extents(HINGE.plate_size, facing, rolled),
            HINGE.plate_mass,
        )
        # AJ1: axis horizontal, perpendicular to the limb (the limb lifts); AJ2 is rolled 90°
        # about the limb, which turns that axis vertical (the limb sweeps sideways).
        axis = np.array([0.0, 0.0, 1.0]) if rolled else np.array([-facing[1], facing[0], 0.0])
        hinges.append(Hinge(index, group, parent_group, pivot, axis))
        group_of[index] = group
        for child in body.children[index].values():
            attach[child] = servo_centre + facing * (
                HINGE.servo_size[0] / 2.0 + HINGE.plate_size[0]
            )
    return Layout(tuple(boxes), tuple(hinges), tuple(group_parent))


def adjacent_pairs(body: Body) -> set[tuple[int, int]]:
    """Module index pairs ``(low, high)`` that are mounted on each other."""
    return {
        (min(i, m.parent), max(i, m.parent))
        for i, m in enumerate(body.modules)
        if m.parent is not None
    }


def rest_overlaps(body: Body, layout: Layout | None = None) -> list[tuple[int, int]]:
    """Pairs of non-adjacent modules whose boxes interpenetrate at rest (an invalid body).

    Returns sorted ``(module_a, module_b)`` pairs, a < b; empty for a valid body.
    """
    layout = layout or rest_layout(body)
    adjacent = adjacent_pairs(body)
    centres = np.array([b.center for b in layout.boxes])
    halves = np.array([b.half for b in layout.boxes])
    modules = np.array([b.module for b in layout.boxes])
    # Interpenetration depth on each axis for every box pair, (nbox, nbox, 3).
    depth = (halves[:, None, :] + halves[None, :, :]) - np.abs(
        centres[:, None, :] - centres[None, :, :]
    )
    hits = np.argwhere(np.all(depth > OVERLAP_TOLERANCE_M, axis=2))
    found: set[tuple[int, int]] = set()
    for a, b in hits:
        ma, mb = int(modules[a]), int(modules[b])
        pair = (min(ma, mb), max(ma, mb))
        if ma != mb and pair not in adjacent:
            found.add(pair)
    return sorted(found)
