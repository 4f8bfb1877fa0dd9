"""Properties of decoding, the JSON form and variation over random grammars (hypothesis)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from evogait.core.body import SLOTS_OF, Body, decode, develop, turn
from evogait.core.descriptors import describe
from evogait.core.genome import (
    CORE,
    Genotype,
    SentenceToken,
    crossover,
    genotype_from_json,
    genotype_to_json,
    mutate,
    random_genotype,
)
from support.strategies import genotypes, sentences


def assert_well_formed(body: Body, max_modules: int) -> None:
    assert 1 <= len(body.modules) <= max_modules
    cells = [m.cell for m in body.modules]
    assert len(set(cells)) == len(cells), "two modules share a cell"
    assert body.modules[0].cell == (0, 0)
    for index, module in enumerate(body.modules[1:], start=1):
        assert module.parent is not None and module.slot is not None
        parent = body.modules[module.parent]
        assert module.slot in SLOTS_OF[parent.kind]
        assert body.children[module.parent][module.slot] == index
        direction = turn(parent.facing, module.slot)
        assert module.facing == direction
        assert module.cell == (parent.cell[0] + direction[0], parent.cell[1] + direction[1])
    assert body.brain_weights().shape == (body.num_hinges, 3)
    assert np.all(np.abs(body.brain_weights()) <= 1.0)


@given(sentences(), st.integers(1, 60))
def test_decoding_any_token_list_gives_a_valid_body(
    sentence: list[SentenceToken], limit: int
) -> None:
    body = decode(sentence, max_modules=limit)
    assert_well_formed(body, limit)
    d = describe(body)
    assert d.absolute_size == len(body.modules) == d.bricks + d.hinges + 1
    for ratio in (d.proportion, d.limbs, d.coverage, d.branching, d.length_of_limbs, d.symmetry):
        assert 0.0 <= ratio <= 1.0


@settings(max_examples=150, deadline=None)
@given(genotypes())
def test_developing_any_grammar_gives_a_valid_body(genotype: Genotype) -> None:
    assert_well_formed(develop(genotype), 50)


@given(genotypes())
def test_json_round_trips_exactly(genotype: Genotype) -> None:
    text = genotype_to_json(genotype)
    again = genotype_from_json(text)
    assert again == genotype
    assert genotype_to_json(again) == text


@settings(deadline=None)
@given(genotypes(), st.integers(0, 2**32 - 1))
def test_mutation_gives_valid_genotypes_deterministically(genotype: Genotype, seed: int) -> None:
    child = mutate(genotype, np.random.default_rng(seed))
    assert child == mutate(genotype, np.random.default_rng(seed))
    assert genotype_from_json(genotype_to_json(child)) == child  # revalidates every token
    assert child.rules[CORE][0].symbol == CORE
    assert_well_formed(develop(child), 50)


@settings(deadline=None)
@given(genotypes(), genotypes(), st.integers(0, 2**32 - 1))
def test_crossover_takes_whole_rules_from_the_parents(a: Genotype, b: Genotype, seed: int) -> None:
    child = crossover(a, b, np.random.default_rng(seed))
    assert child == crossover(a, b, np.random.default_rng(seed))
    for name, rule in child.rules.items():
        assert rule in (a.rules[name], b.rules[name])
    assert genotype_from_json(genotype_to_json(child)) == child


@given(st.integers(0, 2**32 - 1))
def test_random_genotypes_follow_the_segment_layout(seed: int) -> None:
    genotype = random_genotype(np.random.default_rng(seed))
    assert genotype == random_genotype(np.random.default_rng(seed))
    lengths = {name: len(rule) - (name == CORE) for name, rule in genotype.rules.items()}
    assert len(set(lengths.values())) == 1 and next(iter(lengths.values())) in (3, 6, 9)
    for name, rule in genotype.rules.items():
        segments = rule[1:] if name == CORE else rule
        for k in range(0, len(segments), 3):
            mount, module, move = segments[k : k + 3]
            assert mount.symbol.startswith("add")
            assert module.symbol in ("B", "AJ1", "AJ2")
            assert move.symbol.startswith("move")
