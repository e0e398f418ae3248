"""Training data for rule learning: experiences indexed by action, with their changes and the
default rule's log-likelihood.

For a transition (s, a, s') the primitive changes are Δ⁺ = facts(s') − facts(s) and
Δ⁻ = facts(s) − facts(s'). Under the default rule with noise probability q,

    log P_default(s' | s, a) = log(1 − q)          if Δ⁺ = Δ⁻ = ∅,
                               log(q · p_min)      otherwise.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

from pbi.symbols.experience import Experience
from pbi.symbols.literal import Atom
from pbi.symbols.state import DERIVED_ARITY, DERIVED_FUNCTIONS, DERIVED_PREDICATES


@dataclass(frozen=True)
class Example:
    """One experience prepared for learning (``index`` is its position in the training set)."""

    index: int
    exp: Experience
    added: frozenset[Atom]
    removed: frozenset[Atom]

    @property
    def changed(self) -> bool:
        return bool(self.added or self.removed)


@dataclass(frozen=True)
class Vocabulary:
    """The symbols seen in the data: predicates and functions with their arities (primitive and
    derived), and the integer values each function takes (for comparison thresholds)."""

    predicates: tuple[tuple[str, int], ...]
    functions: tuple[tuple[str, int], ...]
    function_values: dict[str, tuple[int, ...]] = field(hash=False, compare=False)


def prepare(exps: Iterable[Experience]) -> list[Example]:
    out = []
    for i, e in enumerate(exps):
        out.append(Example(i, e, e.next.facts - e.state.facts, e.state.facts - e.next.facts))
    return out


def by_action(examples: Sequence[Example]) -> dict[tuple[str, int], list[Example]]:
    """Examples grouped by action name and arity, in data order; keys sorted."""
    groups: dict[tuple[str, int], list[Example]] = {}
    for ex in examples:
        groups.setdefault((ex.exp.action.name, len(ex.exp.action.args)), []).append(ex)
    return dict(sorted(groups.items()))


def vocabulary(examples: Sequence[Example]) -> Vocabulary:
    preds: set[tuple[str, int]] = set()
    funcs: dict[tuple[str, int], set[int]] = {}
    for ex in examples:
        for s in (ex.exp.state, ex.exp.next):
            for a in s.facts:
                preds.add((a.name, len(a.args)))
        for term, v in ex.exp.state.all_values.items():
            funcs.setdefault((term.name, len(term.args)), set()).add(v)
    for name in DERIVED_PREDICATES:
        preds.add((name, DERIVED_ARITY[name]))
    for name in DERIVED_FUNCTIONS:
        funcs.setdefault((name, DERIVED_ARITY[name]), set())
    values = {name: tuple(sorted(vs)) for (name, _), vs in funcs.items()}
    return Vocabulary(tuple(sorted(preds)), tuple(sorted(funcs)), values)


def default_log_likelihood(changed: bool, q: float, p_min: float) -> float:
    if changed:
        return math.log(q * p_min) if q * p_min > 0 else -math.inf
    return math.log1p(-q) if q < 1 else -math.inf
