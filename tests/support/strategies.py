"""Hypothesis strategies for grammars and token lists."""

from __future__ import annotations

from hypothesis import strategies as st

from evogait.core.genome import (
    CORE,
    HINGE_SYMBOLS,
    MODULE_SYMBOLS,
    MOUNT_COMMANDS,
    MOVE_COMMANDS,
    PLACEABLE_SYMBOLS,
    Genotype,
    SentenceToken,
    Token,
)

weights = st.tuples(*[st.floats(-1.0, 1.0, allow_nan=False, allow_subnormal=False)] * 3)


@st.composite
def tokens(draw: st.DrawFn, *, allow_core: bool = False) -> Token:
    symbols = (
        *MOUNT_COMMANDS,
        *MOVE_COMMANDS,
        *PLACEABLE_SYMBOLS,
        *((CORE,) if allow_core else ()),
    )
    symbol = draw(st.sampled_from(symbols))
    return Token(symbol, draw(weights) if symbol in HINGE_SYMBOLS else None)


@st.composite
def genotypes(draw: st.DrawFn, max_rule_length: int = 8) -> Genotype:
    rules = {}
    for name in MODULE_SYMBOLS:
        body = draw(st.lists(tokens(), max_size=max_rule_length))
        rules[name] = (Token(CORE), *body) if name == CORE else tuple(body)
    return Genotype(rules)


@st.composite
def sentences(draw: st.DrawFn) -> list[SentenceToken]:
    raw = draw(st.lists(tokens(allow_core=True), max_size=300))
    return [SentenceToken(t, None, i) for i, t in enumerate(raw)]
