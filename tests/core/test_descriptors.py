"""Descriptors of hand-made bodies, worked out by hand from SPEC §7."""

from __future__ import annotations

from typing import Any

import pytest

from evogait.core.body import Body, decode
from evogait.core.descriptors import DESCRIPTOR_NAMES, describe, max_limbs
from evogait.core.genome import SentenceToken, token_from_json


def body_of(*raw: Any) -> Body:
    return decode([SentenceToken(token_from_json(t, "t"), None, i) for i, t in enumerate(raw)])


@pytest.mark.parametrize(
    ("size", "expected"),
    list(zip(range(1, 15), [0, 1, 2, 3, 4, 4, 5, 6, 6, 7, 8, 8, 9, 10], strict=True)),
)
def test_max_limbs_table(size: int, expected: int) -> None:
    assert max_limbs(size) == expected


def test_core_alone() -> None:
    d = describe(body_of("C"))
    assert d.as_dict() == {
        "absolute_size": 1,
        "bricks": 0,
        "hinges": 0,
        "width": 1,
        "height": 1,
        "proportion": 1.0,
        "limbs": 0.0,
        "coverage": 1.0,
        "branching": 0.0,
        "length_of_limbs": 0.0,
        "symmetry": 0.0,
    }
    assert tuple(d.as_dict()) == DESCRIPTOR_NAMES


def test_snake() -> None:
    # core → AJ1 → brick → AJ2 in a straight line along +x.
    d = describe(body_of("C", "addf", {"AJ1": [0, 0, 0]}, "addf", "B", "addf", {"AJ2": [0, 0, 0]}))
    assert (d.absolute_size, d.bricks, d.hinges) == (4, 1, 2)
    assert (d.width, d.height, d.proportion) == (4, 1, 0.25)
    assert d.limbs == pytest.approx(1 / 3)  # one leaf, l_max(4) = 3
    assert d.coverage == 1.0
    assert d.branching == 0.0  # m < 5
    assert d.length_of_limbs == 1.0  # hinge and brick have one child each, m − 2 = 2
    assert d.symmetry == 0.0  # every cell lies on the front axis; nothing mirrors across x = 0


def test_plus_shape_is_fully_branched_and_symmetric() -> None:
    three = ("C", "addf", "B", "moveb", "addl", "B", "moveb", "addr", "B", "moveb")
    d = describe(body_of(*three, "addf", "B"))
    assert (d.absolute_size, d.width, d.height, d.proportion) == (5, 3, 3, 1.0)
    assert d.limbs == 1.0  # four leaves, l_max(5) = 4
    assert d.coverage == pytest.approx(5 / 9)
    assert d.branching == 1.0  # the core has four children; ⌊(5 − 2)/3⌋ = 1
    assert d.length_of_limbs == 0.0
    assert d.symmetry == 1.0


def test_mixed_body() -> None:
    # Cells (0,0) core, (1,0), (1,1), (0,1), (0,−1).
    d = describe(
        body_of("C", "addf", "B", "addl", "B", "moveb", "moveb", "addl", "B", "moveb", "addr", "B")
    )
    assert (d.width, d.height) == (2, 3)
    assert d.proportion == pytest.approx(2 / 3)
    assert d.limbs == pytest.approx(3 / 4)
    assert d.coverage == pytest.approx(5 / 6)
    assert d.branching == 0.0  # the core has three children, the bricks fewer
    assert d.length_of_limbs == pytest.approx(1 / 3)
    # Across the front axis: (0,1) and (0,−1) mirror each other, (1,1) does not → 2/3.
    # Across the side axis: (1,0) and (1,1) have no mirror → 0.
    assert d.symmetry == pytest.approx(2 / 3)


def test_brick_with_three_children_counts_as_branching() -> None:
    d = describe(body_of("C", "addf", "B", "addf", "B", "moveb", "addl", "B", "moveb", "addr", "B"))
    assert d.absolute_size == 5
    assert d.branching == 1.0
    assert d.length_of_limbs == 0.0  # the first brick has 3 children, the others none
    assert d.limbs == pytest.approx(3 / 4)


def test_symmetry_takes_the_better_axis() -> None:
    three = ("C", "addf", "B", "moveb", "addl", "B", "moveb", "addr", "B", "moveb")
    # The plus with a fifth brick on the left brick's front: cells (1,0), (0,1), (0,−1),
    # (−1,0), (0,2). Across the front axis (0,2) has no mirror → 2/3; across the side axis
    # (1,0) ↔ (−1,0) → 2/2. The descriptor is the larger.
    d = describe(body_of(*three, "addf", "B", "moveb", "movel", "addf", "B"))
    assert sorted(d.as_dict().items())[0] == ("absolute_size", 6)
    assert d.symmetry == 1.0
    assert (d.width, d.height) == (3, 4)
