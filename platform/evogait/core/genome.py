"""The L-system genotype: alphabet, production rules, rewriting, variation and the JSON form.

A genotype is a grammar G = (V, w, P) with the axiom w = ``C`` and one production rule per module
symbol (SPEC §2). Hinge symbols (``AJ1``/``AJ2``) carry their own three CPG weights
``(w_xy, w_yx, w_xo)`` in [-1, 1], so the grammar encodes the brain together with the body.

Everything here is pure: no I/O, and every stochastic function takes an explicit
``numpy.random.Generator``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

FORMAT: Final = "evogait-lsystem/1"

CORE: Final = "C"
BRICK: Final = "B"
HINGE_SYMBOLS: Final = ("AJ1", "AJ2")
MODULE_SYMBOLS: Final = (CORE, BRICK, *HINGE_SYMBOLS)
#: Module symbols that may appear anywhere (the core only leads the ``C`` rule).
PLACEABLE_SYMBOLS: Final = (BRICK, *HINGE_SYMBOLS)
MOUNT_COMMANDS: Final = ("addf", "addl", "addr")
MOVE_COMMANDS: Final = ("movef", "movel", "mover", "moveb")
SYMBOL_CATEGORIES: Final = (MOUNT_COMMANDS, PLACEABLE_SYMBOLS, MOVE_COMMANDS)
ALL_SYMBOLS: Final = frozenset((*MODULE_SYMBOLS, *MOUNT_COMMANDS, *MOVE_COMMANDS))

REWRITE_ITERATIONS: Final = 3
WEIGHT_PERTURBATION_SD: Final = 0.1

Weights = tuple[float, float, float]


class GenomeFormatError(ValueError):
    """A genotype document is malformed; the message names the offending place (``rules.B[2]``)."""


@dataclass(frozen=True, slots=True)
class Token:
    """One symbol of a rule or sentence; hinge symbols carry their CPG weights."""

    symbol: str
    weights: Weights | None = None

    @property
    def is_hinge(self) -> bool:
        return self.symbol in HINGE_SYMBOLS

    @property
    def is_module(self) -> bool:
        return self.symbol in MODULE_SYMBOLS


@dataclass(frozen=True, slots=True)
class SentenceToken:
    """A token of the rewritten sentence with the rule position it was copied from.

    ``rule`` is ``None`` only for the bare axiom (a sentence rewritten zero times). The origin
    lets Lamarckian evolution write learned weights back into the token that made a hinge.
    """

    token: Token
    rule: str | None
    position: int


@dataclass(frozen=True, slots=True)
class Genotype:
    """An L-system grammar: one production rule (a token tuple) per module symbol."""

    rules: Mapping[str, tuple[Token, ...]]

    def __post_init__(self) -> None:
        missing = [s for s in MODULE_SYMBOLS if s not in self.rules]
        if missing:
            raise GenomeFormatError(f"rules: missing rule {missing[0]!r}")
        extra = [s for s in self.rules if s not in MODULE_SYMBOLS]
        if extra:
            raise GenomeFormatError(f"rules: unknown rule {extra[0]!r}")
        core_rule = self.rules[CORE]
        if not core_rule or core_rule[0].symbol != CORE:
            raise GenomeFormatError('rules.C: the C rule must start with "C"')
        for name in MODULE_SYMBOLS:
            for position, token in enumerate(self.rules[name]):
                _check_token(token, f"rules.{name}[{position}]")
                if token.symbol == CORE and not (name == CORE and position == 0):
                    raise GenomeFormatError(
                        f'rules.{name}[{position}]: "C" may only lead the C rule'
                    )
        # Freeze the mapping in canonical order so equality and hashing are stable.
        object.__setattr__(self, "rules", {s: tuple(self.rules[s]) for s in MODULE_SYMBOLS})

    def __hash__(self) -> int:
        return hash(tuple(self.rules[s] for s in MODULE_SYMBOLS))

    def with_rule(self, symbol: str, rule: Iterable[Token]) -> Genotype:
        """A copy with one rule replaced."""
        rules = dict(self.rules)
        rules[symbol] = tuple(rule)
        return Genotype(rules)

    def hinge_positions(self) -> list[tuple[str, int]]:
        """Every (rule, position) that holds a hinge token, in rule order."""
        return [
            (name, i)
            for name in MODULE_SYMBOLS
            for i, token in enumerate(self.rules[name])
            if token.is_hinge
        ]


def _check_token(token: Token, where: str) -> None:
    if token.symbol not in ALL_SYMBOLS:
        raise GenomeFormatError(f"{where}: unknown token {token.symbol!r}")
    if token.is_hinge:
        if token.weights is None or len(token.weights) != 3:
            raise GenomeFormatError(f"{where}: a hinge needs exactly three weights")
        for k, w in enumerate(token.weights):
            if isinstance(w, bool) or not isinstance(w, int | float) or not math.isfinite(w):
                raise GenomeFormatError(f"{where}: weight {k} is not a finite number: {w!r}")
            if not -1.0 <= w <= 1.0:
                raise GenomeFormatError(f"{where}: weight {k} is outside [-1, 1]: {w!r}")
    elif token.weights is not None:
        raise GenomeFormatError(f"{where}: only hinge symbols carry weights")


# --------------------------------------------------------------------------------------------
# Rewriting


def rewrite(genotype: Genotype, iterations: int = REWRITE_ITERATIONS) -> list[SentenceToken]:
    """Rewrite the axiom ``C`` ``iterations`` times, replacing every module symbol at once.

    Commands are copied through unchanged; a rule copied into the sentence brings its hinge
    weights along, and each copied token remembers its rule and position.
    """
    sentence = [SentenceToken(Token(CORE), None, 0)]
    for _ in range(iterations):
        rewritten: list[SentenceToken] = []
        for item in sentence:
            if item.token.is_module:
                rule = genotype.rules[item.token.symbol]
                rewritten.extend(SentenceToken(t, item.token.symbol, i) for i, t in enumerate(rule))
            else:
                rewritten.append(item)
        sentence = rewritten
    return sentence


# --------------------------------------------------------------------------------------------
# Random genotypes and variation


def random_weights(rng: np.random.Generator) -> Weights:
    """Three CPG weights drawn U(-1, 1)."""
    w = rng.uniform(-1.0, 1.0, size=3)
    return (float(w[0]), float(w[1]), float(w[2]))


def _token_for(symbol: str, rng: np.random.Generator) -> Token:
    return Token(symbol, random_weights(rng) if symbol in HINGE_SYMBOLS else None)


def _choice(options: Sequence[str], rng: np.random.Generator) -> str:
    return options[int(rng.integers(len(options)))]


def random_genotype(rng: np.random.Generator) -> Genotype:
    """A random grammar: s ∈ {1, 2, 3} segments ``[mount, module, move]`` in every rule."""
    segments = int(rng.integers(1, 4))
    rules: dict[str, tuple[Token, ...]] = {}
    for name in MODULE_SYMBOLS:
        tokens: list[Token] = [Token(CORE)] if name == CORE else []
        for _ in range(segments):
            tokens.append(Token(_choice(MOUNT_COMMANDS, rng)))
            tokens.append(_token_for(_choice(PLACEABLE_SYMBOLS, rng), rng))
            tokens.append(Token(_choice(MOVE_COMMANDS, rng)))
        rules[name] = tuple(tokens)
    return Genotype(rules)


def _first_editable(rule_name: str) -> int:
    """Index of the first token a mutation may touch (the C rule's leading ``C`` is fixed)."""
    return 1 if rule_name == CORE else 0


def _mutate_delete(genotype: Genotype, rng: np.random.Generator) -> Genotype:
    candidates = [s for s in MODULE_SYMBOLS if len(genotype.rules[s]) > _first_editable(s)]
    if not candidates:
        return genotype
    name = _choice(candidates, rng)
    rule = list(genotype.rules[name])
    del rule[int(rng.integers(_first_editable(name), len(rule)))]
    return genotype.with_rule(name, rule)


def _mutate_swap(genotype: Genotype, rng: np.random.Generator) -> Genotype:
    candidates = [s for s in MODULE_SYMBOLS if len(genotype.rules[s]) - _first_editable(s) >= 2]
    if not candidates:
        return genotype
    name = _choice(candidates, rng)
    rule = list(genotype.rules[name])
    start = _first_editable(name)
    i, j = (int(k) + start for k in rng.choice(len(rule) - start, size=2, replace=False))
    rule[i], rule[j] = rule[j], rule[i]
    return genotype.with_rule(name, rule)


def _mutate_add(genotype: Genotype, rng: np.random.Generator) -> Genotype:
    name = _choice(MODULE_SYMBOLS, rng)
    category = SYMBOL_CATEGORIES[int(rng.integers(len(SYMBOL_CATEGORIES)))]
    token = _token_for(_choice(category, rng), rng)
    rule = list(genotype.rules[name])
    rule.insert(int(rng.integers(_first_editable(name), len(rule) + 1)), token)
    return genotype.with_rule(name, rule)


def _mutate_perturb(genotype: Genotype, rng: np.random.Generator) -> Genotype:
    positions = genotype.hinge_positions()
    if not positions:
        return genotype
    name, index = positions[int(rng.integers(len(positions)))]
    rule = list(genotype.rules[name])
    old = rule[index]
    assert old.weights is not None
    noisy = np.clip(np.asarray(old.weights) + rng.normal(0.0, WEIGHT_PERTURBATION_SD, 3), -1, 1)
    rule[index] = Token(old.symbol, (float(noisy[0]), float(noisy[1]), float(noisy[2])))
    return genotype.with_rule(name, rule)


MUTATION_OPERATORS: Final = (_mutate_delete, _mutate_swap, _mutate_add, _mutate_perturb)


def mutate(genotype: Genotype, rng: np.random.Generator) -> Genotype:
    """Apply one mutation operator, chosen uniformly (SPEC §2).

    An operator that has nothing to act on (no hinge to perturb, a rule too short to swap)
    leaves the genotype unchanged rather than silently picking another operator, so the operator
    frequencies stay uniform.
    """
    operator = MUTATION_OPERATORS[int(rng.integers(len(MUTATION_OPERATORS)))]
    return operator(genotype, rng)


def crossover(first: Genotype, second: Genotype, rng: np.random.Generator) -> Genotype:
    """Take each module symbol's whole rule from a parent chosen uniformly."""
    picks = rng.integers(2, size=len(MODULE_SYMBOLS))
    return Genotype(
        {
            name: (first if pick == 0 else second).rules[name]
            for name, pick in zip(MODULE_SYMBOLS, picks, strict=True)
        }
    )


# --------------------------------------------------------------------------------------------
# JSON form


def token_to_json(token: Token) -> str | dict[str, list[float]]:
    if token.weights is None:
        return token.symbol
    return {token.symbol: list(token.weights)}


def token_from_json(raw: Any, where: str) -> Token:
    if isinstance(raw, str):
        if raw in HINGE_SYMBOLS:
            raise GenomeFormatError(f'{where}: a hinge is written {{"{raw}": [w_xy, w_yx, w_xo]}}')
        if raw not in ALL_SYMBOLS:
            raise GenomeFormatError(f"{where}: unknown token {raw!r}")
        return Token(raw)
    if isinstance(raw, dict) and len(raw) == 1:
        ((symbol, weights),) = raw.items()
        if symbol not in HINGE_SYMBOLS:
            raise GenomeFormatError(f"{where}: unknown hinge token {symbol!r}")
        if not isinstance(weights, list) or len(weights) != 3:
            raise GenomeFormatError(f"{where}: a hinge needs a list of exactly three weights")
        for k, w in enumerate(weights):
            if isinstance(w, bool) or not isinstance(w, int | float):
                raise GenomeFormatError(f"{where}: weight {k} is not a number: {w!r}")
        token = Token(symbol, (float(weights[0]), float(weights[1]), float(weights[2])))
        _check_token(token, where)
        return token
    raise GenomeFormatError(f"{where}: a token is a symbol string or a hinge object, got {raw!r}")


def genotype_to_dict(genotype: Genotype) -> dict[str, Any]:
    """The versioned JSON-ready form ``{"format": ..., "rules": {...}}``."""
    return {
        "format": FORMAT,
        "rules": {
            name: [token_to_json(t) for t in genotype.rules[name]] for name in MODULE_SYMBOLS
        },
    }


def genotype_from_dict(document: Any) -> Genotype:
    """Parse and validate the JSON-ready form; raises :class:`GenomeFormatError`."""
    if not isinstance(document, dict):
        raise GenomeFormatError("genotype: expected a JSON object")
    if document.get("format") != FORMAT:
        raise GenomeFormatError(f"format: expected {FORMAT!r}, got {document.get('format')!r}")
    unknown = sorted(set(document) - {"format", "rules"})
    if unknown:
        raise GenomeFormatError(f"{unknown[0]}: unknown field")
    rules = document.get("rules")
    if not isinstance(rules, dict):
        raise GenomeFormatError("rules: expected an object with the rules C, B, AJ1 and AJ2")
    parsed: dict[str, tuple[Token, ...]] = {}
    for name in MODULE_SYMBOLS:
        if name not in rules:
            raise GenomeFormatError(f"rules: missing rule {name!r}")
        raw_rule = rules[name]
        if not isinstance(raw_rule, list):
            raise GenomeFormatError(f"rules.{name}: expected a list of tokens")
        parsed[name] = tuple(
            token_from_json(raw, f"rules.{name}[{i}]") for i, raw in enumerate(raw_rule)
        )
    for name in rules:
        if name not in MODULE_SYMBOLS:
            raise GenomeFormatError(f"rules: unknown rule {name!r}")
    return Genotype(parsed)


def genotype_to_json(genotype: Genotype) -> str:
    """Compact, stable JSON text; floats are written with ``repr`` so they round-trip exactly."""
    return json.dumps(genotype_to_dict(genotype), separators=(", ", ": "), allow_nan=False)


def genotype_from_json(text: str) -> Genotype:
    try:
        document = json.loads(text)
    except json.JSONDecodeError as error:
        raise GenomeFormatError(
            f"not JSON: {error.msg} at line {error.lineno}, column {error.colno}"
        ) from None
    return genotype_from_dict(document)
