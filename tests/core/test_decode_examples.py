"""Hand-worked decodings: each cursor rule of SPEC §2 pinned to the body it must give."""

from __future__ import annotations

from typing import Any

import pytest

from evogait.core.body import Body, ModuleKind, Slot, decode, develop
from evogait.core.genome import (
    SentenceToken,
    genotype_from_dict,
    rewrite,
    token_from_json,
    token_to_json,
)

H1: dict[str, Any] = {"AJ1": [0.1, 0.2, 0.3]}
H2: dict[str, Any] = {"AJ2": [-0.4, 0.5, -0.6]}


def sentence(*raw: Any) -> list[SentenceToken]:
    return [SentenceToken(token_from_json(t, f"[{i}]"), None, i) for i, t in enumerate(raw)]


def layout(body: Body) -> list[tuple[int, int, str]]:
    return body.cells()


def test_core_alone() -> None:
    body = decode(sentence("C"))
    assert layout(body) == [(0, 0, "core")]
    assert body.brain() == []


def test_children_sit_on_their_slot_and_face_away_from_the_parent() -> None:
    body = decode(sentence("C", "addf", "B", "moveb", "addl", "B", "moveb", "addr", "B"))
    assert layout(body) == [(0, 0, "core"), (1, 0, "brick"), (0, 1, "brick"), (0, -1, "brick")]
    assert [m.facing for m in body.modules[1:]] == [(1, 0), (0, 1), (0, -1)]
    assert body.children[0] == {Slot.FRONT: 1, Slot.LEFT: 2, Slot.RIGHT: 3}


def test_slots_turn_with_the_parent_facing() -> None:
    # A brick on the core's left faces +y; its own left is then −x.
    body = decode(sentence("C", "addl", "B", "addl", "B", "addr", "B"))
    assert layout(body) == [(0, 0, "core"), (0, 1, "brick"), (-1, 1, "brick"), (-1, 2, "brick")]
    assert [m.facing for m in body.modules] == [(1, 0), (0, 1), (-1, 0), (0, 1)]


def test_failed_placement_keeps_the_pending_mount() -> None:
    # addf AJ1 fails (the core's front is taken); the pending front mount then places the
    # last brick on the front of the brick the cursor moved to.
    body = decode(sentence("C", "addf", "B", "moveb", "addf", H1, "movef", "B"))
    assert layout(body) == [(0, 0, "core"), (1, 0, "brick"), (2, 0, "brick")]
    assert body.brain() == []


def test_successful_placement_clears_the_pending_mount() -> None:
    body = decode(sentence("C", "addf", "B", "B"))
    assert layout(body) == [(0, 0, "core"), (1, 0, "brick")]


def test_module_without_pending_mount_is_ignored() -> None:
    body = decode(sentence("C", "B", H1, "addl", "B"))
    assert layout(body) == [(0, 0, "core"), (0, 1, "brick")]


def test_occupied_target_cell_fails_placement() -> None:
    # A spiral of left turns comes back to the core's cell: the fourth brick cannot go there.
    body = decode(sentence("C", "addf", "B", "addl", "B", "addl", "B", "addl", "B"))
    assert layout(body) == [(0, 0, "core"), (1, 0, "brick"), (1, 1, "brick"), (0, 1, "brick")]


def test_core_back_is_used_only_when_front_left_and_right_are_taken() -> None:
    three_sides = ("C", "addf", "B", "moveb", "addl", "B", "moveb", "addr", "B", "moveb")
    body = decode(sentence(*three_sides, "addf", "B"))
    assert layout(body)[-1] == (-1, 0, "brick")
    assert body.modules[-1].facing == (-1, 0)
    assert body.children[0][Slot.BACK] == 4

    two_sides = decode(sentence("C", "addf", "B", "moveb", "addl", "B", "moveb", "addf", "B"))
    assert len(two_sides.modules) == 3  # front taken, right still free: no back placement


def test_back_rule_applies_only_to_the_core() -> None:
    # A brick with all three slots taken gets no fourth child.
    body = decode(
        sentence(
            "C",
            "addf",
            "B",
            "addf",
            "B",
            "moveb",
            "addl",
            "B",
            "moveb",
            "addr",
            "B",
            "moveb",
            "addf",
            "B",
        )
    )
    assert len(body.modules) == 5
    assert body.children[1] == {Slot.FRONT: 2, Slot.LEFT: 3, Slot.RIGHT: 4}


def test_moveb_on_an_empty_stack_does_nothing() -> None:
    body = decode(sentence("C", "moveb", "addf", "B", "moveb", "moveb", "addl", "B"))
    assert layout(body) == [(0, 0, "core"), (1, 0, "brick"), (0, 1, "brick")]


def test_move_to_a_missing_child_does_nothing() -> None:
    # movel finds no left child on the brick, so neither the cursor nor the stack changes;
    # moveb then pops back to the core, and the last brick goes on the core's right.
    body = decode(sentence("C", "addf", "B", "movel", "moveb", "addr", "B"))
    assert layout(body) == [(0, 0, "core"), (1, 0, "brick"), (0, -1, "brick")]


def test_hinges_have_only_a_front_slot() -> None:
    # addl and addr on a hinge mount on its front; the brick continues along the limb.
    body = decode(sentence("C", "addf", H1, "addl", "B", "moveb", "moveb", "addr", H2, "addr", "B"))
    assert layout(body) == [
        (0, 0, "core"),
        (1, 0, "AJ1"),
        (2, 0, "brick"),
        (0, -1, "AJ2"),
        (0, -2, "brick"),
    ]
    assert body.children[1] == {Slot.FRONT: 2}
    assert body.children[3] == {Slot.FRONT: 4}


def test_side_moves_on_a_hinge_go_to_its_front_child() -> None:
    body = decode(
        sentence("C", "addf", H1, "addf", "B", "moveb", "moveb", "movef", "movel", "addl", "B")
    )
    # movef: core → hinge; movel on the hinge: → its front brick; addl: the brick's left.
    assert layout(body)[-1] == (2, 1, "brick")


def test_brain_follows_decode_order_with_token_weights() -> None:
    body = decode(sentence("C", "addl", H2, "moveb", "addf", H1))
    assert body.brain() == [
        {"cell": [0, 1], "kind": "AJ2", "weights": [-0.4, 0.5, -0.6]},
        {"cell": [1, 0], "kind": "AJ1", "weights": [0.1, 0.2, 0.3]},
    ]
    assert body.brain_weights().shape == (2, 3)
    assert [m.kind for m in body.modules] == [ModuleKind.CORE, ModuleKind.AJ2, ModuleKind.AJ1]


@pytest.mark.parametrize("limit", [1, 2, 3])
def test_max_modules_caps_the_body(limit: int) -> None:
    body = decode(sentence("C", "addf", "B", "addf", "B", "addf", "B"), max_modules=limit)
    assert len(body.modules) == limit


def test_body_tree_form() -> None:
    body = decode(sentence("C", "addf", H1, "addf", "B", "moveb", "moveb", "addl", "B"))
    assert body.to_tree() == {
        "kind": "core",
        "children": {
            "front": {
                "kind": "AJ1",
                "weights": [0.1, 0.2, 0.3],
                "children": {"front": {"kind": "brick"}},
            },
            "left": {"kind": "brick"},
        },
    }


def test_develop_rewrites_three_times_and_records_token_origins() -> None:
    # C → C addf AJ1 and AJ1 → addf B. Rewriting gives
    #   1: C addf AJ1
    #   2: C addf AJ1 addf addf B
    #   3: C addf AJ1 addf addf B addf addf
    # so the hinge from the C rule's position 2 carries a brick on its front.
    genotype = genotype_from_dict(
        {
            "format": "evogait-lsystem/1",
            "rules": {"C": ["C", "addf", H1], "B": [], "AJ1": ["addf", "B"], "AJ2": []},
        }
    )
    body = develop(genotype)
    assert [token_to_json(t.token) for t in rewrite(genotype)] == [
        "C",
        "addf",
        H1,
        "addf",
        "addf",
        "B",
        "addf",
        "addf",
    ]
    assert layout(body) == [(0, 0, "core"), (1, 0, "AJ1"), (2, 0, "brick")]
    assert body.modules[1].origin == ("C", 2)
