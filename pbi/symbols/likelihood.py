"""The likelihood P(s' | s, a) of a rule set (shared/formats.md, "Rules", semantics 1–4).

Coverage. A rule r covers (s, a) when a unifies with r's action (binding the argument variables)
and exactly one assignment of r's deictic references to objects of s makes every context literal
hold; all variables of a rule bind to pairwise distinct objects.

Likelihood. If exactly one rule r covers (s, a), with binding σ,

    P(s' | s, a) = Σ_{o : apply(s, σ(changes_o)) = s'} p_o  +  p_noise(r) · p_min,

comparing primitive facts (values do not change). Otherwise the default rule applies:

    P(s' | s, a) = 1 − p_noise(default)   if s' = s,      p_noise(default) · p_min   else.

The figure of merit of a rule set on experiences is the mean of log P(s' | s, a).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from functools import lru_cache

from pbi.symbols.experience import Experience
from pbi.symbols.literal import Atom, Comparison, Literal, is_variable
from pbi.symbols.rules import Outcome, Rule, RuleSet
from pbi.symbols.state import State


@dataclass(frozen=True)
class _Compiled:
    """A rule's deictic references in binding order, with the checks that become decidable
    (all of their variables bound) after each of them; ``ground`` before any is bound."""

    refs: tuple[str, ...]
    ground: tuple[Literal | Comparison, ...]
    checks: tuple[tuple[Literal | Comparison, ...], ...]
    generators: tuple[tuple[str, int, int, tuple[tuple[int, str], ...]] | None, ...]


@lru_cache(maxsize=65536)
def _compile(rule: Rule) -> _Compiled:
    args = set(rule.action.variables())
    refs = rule.deictic_references()
    order = {v: i for i, v in enumerate(refs)}
    ground: list[Literal | Comparison] = []
    checks: list[list[Literal | Comparison]] = [[] for _ in refs]
    for lit in rule.context:
        level = max((order[v] for v in lit.variables() if v not in args), default=-1)
        (ground if level < 0 else checks[level]).append(lit)
    generators: list[tuple[str, int, int, tuple[tuple[int, str], ...]] | None] = []
    for k, v in enumerate(refs):
        gen = None
        for lit in checks[k]:
            if isinstance(lit, Literal) and lit.positive and lit.atom.name != "inhandNil":
                pos = [j for j, a in enumerate(lit.atom.args) if a == v]
                others = tuple((j, a) for j, a in enumerate(lit.atom.args) if a != v)
                gen = (lit.atom.name, len(lit.atom.args), pos[0], others)
                break
        generators.append(gen)
    return _Compiled(refs, tuple(ground), tuple(tuple(c) for c in checks), tuple(generators))


def unify_action(rule_action: Atom, action: Atom) -> dict[str, str] | None:
    """The binding of the rule's action variables to the ground action's objects, or None when
    the names, arities or constants differ or two variables would share an object."""
    if rule_action.name != action.name or len(rule_action.args) != len(action.args):
        return None
    binding: dict[str, str] = {}
    for term, obj in zip(rule_action.args, action.args, strict=True):
        if is_variable(term):
            binding[term] = obj
        elif term != obj:
            return None
    if len(set(binding.values())) != len(binding):
        return None
    return binding


def covering_bindings(
    rule: Rule, state: State, action: Atom, limit: int | None = None
) -> list[dict[str, str]]:
    """All full bindings (action arguments and deictic references, pairwise distinct objects)
    under which every context literal of ``rule`` holds in ``state``; at most ``limit``."""
    base = unify_action(rule.action, action)
    if base is None:
        return []
    comp = _compile(rule)
    for lit in comp.ground:
        if not state.holds(lit.substitute(base)):
            return []
    out: list[dict[str, str]] = []
    used = set(base.values())
    binding = dict(base)
    rel = state.relations

    def candidates(k: int) -> Iterable[str]:
        gen = comp.generators[k]
        if gen is None:
            return state.objects
        name, arity, j, others = gen
        tuples = rel.get(name, ())
        cands = []
        for t in tuples:
            if len(t) != arity:
                continue
            ok = True
            for i, a in others:
                if t[i] != binding.get(a, a):
                    ok = False
                    break
            if ok:
                cands.append(t[j])
        return sorted(set(cands))

    def extend(k: int) -> bool:
        if k == len(comp.refs):
            out.append(dict(binding))
            return limit is not None and len(out) >= limit
        v = comp.refs[k]
        for obj in candidates(k):
            if obj in used:
                continue
            binding[v] = obj
            if all(state.holds(lit.substitute(binding)) for lit in comp.checks[k]):
                used.add(obj)
                stop = extend(k + 1)
                used.discard(obj)
                if stop:
                    del binding[v]
                    return True
            del binding[v]
        return False

    extend(0)
    return out


def covering_rule(
    rules: RuleSet, state: State, action: Atom
) -> tuple[Rule, dict[str, str]] | None:
    """The unique rule covering (state, action) with its unique binding, or None (default)."""
    found: tuple[Rule, dict[str, str]] | None = None
    for rule in rules.rules:
        bindings = covering_bindings(rule, state, action, limit=2)
        if len(bindings) == 1:
            if found is not None:
                return None
            found = (rule, bindings[0])
    return found


def outcome_gives(outcome: Outcome, binding: Mapping[str, str], state: State, nxt: State) -> bool:
    """Whether the outcome's changes, applied to ``state`` under ``binding``, give ``nxt``'s
    primitive facts."""
    add: set[Atom] = set()
    remove: set[Atom] = set()
    for lit in outcome.changes:
        (add if lit.positive else remove).add(lit.atom.substitute(binding))
    return (state.facts - remove) | add == nxt.facts


def transition_probability(rules: RuleSet, exp: Experience) -> float:
    """P(s' | s, a) per the semantics above."""
    cover = covering_rule(rules, exp.state, exp.action)
    if cover is None:
        if exp.next.facts == exp.state.facts:
            return 1.0 - rules.default_p_noise
        return rules.default_p_noise * rules.p_min
    rule, binding = cover
    p = sum(o.p for o in rule.outcomes if outcome_gives(o, binding, exp.state, exp.next))
    return p + rule.p_noise * rules.p_min


def mean_log_likelihood(rules: RuleSet, exps: Iterable[Experience]) -> float:
    """Σ log P(s' | s, a) / N over the experiences (−inf when some transition has P = 0)."""
    total = 0.0
    n = 0
    for exp in exps:
        p = transition_probability(rules, exp)
        total += math.log(p) if p > 0 else -math.inf
        n += 1
    if n == 0:
        raise ValueError("mean log-likelihood of no experiences")
    return total / n
