"""The likelihood P(s' | s, a) of a rule set (docs/formats.md, "Rules", semantics 1–4).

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
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass

from pbi.symbols.experience import Experience
from pbi.symbols.literal import COMPARISON_OPS, Atom, Comparison, Literal, is_variable
from pbi.symbols.rules import Outcome, Rule, RuleSet
from pbi.symbols.state import State

_EMPTY: frozenset = frozenset()
# a compiled context check: check(state, binding) -> whether the literal holds under binding
_Check = Callable[[State, Mapping[str, str]], bool]


def compile_check(lit: Literal | Comparison) -> _Check:
    """A closure deciding ``lit`` under a binding, specialised for the common arities."""
    atom = lit.term if isinstance(lit, Comparison) else lit.atom
    name = atom.name
    terms = atom.args
    all_vars = all(is_variable(a) for a in terms)

    def key_of() -> Callable[[Mapping[str, str]], tuple[str, ...]]:
        if all_vars and len(terms) == 0:
            return lambda b: ()
        if all_vars and len(terms) == 1:
            (v0,) = terms
            return lambda b: (b[v0],)
        if all_vars and len(terms) == 2:
            v0, v1 = terms
            return lambda b: (b[v0], b[v1])
        spec = tuple((a, is_variable(a)) for a in terms)
        return lambda b: tuple(b[a] if var else a for a, var in spec)

    key = key_of()
    if isinstance(lit, Comparison):
        fn = COMPARISON_OPS[lit.op]
        value = lit.value

        def holds_comparison(state: State, b: Mapping[str, str]) -> bool:
            v = state.value_table.get((name, key(b)))
            return v is not None and fn(v, value)

        return holds_comparison
    if lit.positive:
        return lambda state, b: key(b) in state.relations.get(name, _EMPTY)
    return lambda state, b: key(b) not in state.relations.get(name, _EMPTY)


@dataclass(frozen=True)
class _Compiled:
    """A rule's deictic references in binding order, with the checks that become decidable
    (all of their variables bound) after each of them (``ground``: before any is bound), and for
    each reference a positive literal that generates its candidates, if there is one."""

    refs: tuple[str, ...]
    ground: tuple[_Check, ...]
    checks: tuple[tuple[_Check, ...], ...]
    generators: tuple[tuple[str, int, int, tuple[tuple[int, str], ...]] | None, ...]


def _compile(rule: Rule) -> _Compiled:
    got = rule.__dict__.get("_compiled")
    if got is None:
        got = _compile_rule(rule)
        object.__setattr__(rule, "_compiled", got)
    return got


def _compile_rule(rule: Rule) -> _Compiled:
    args = set(rule.action.variables())
    refs = rule.deictic_references()
    order = {v: i for i, v in enumerate(refs)}
    ground: list[_Check] = []
    checks: list[list[_Check]] = [[] for _ in refs]
    generators: list[tuple[str, int, int, tuple[tuple[int, str], ...]] | None] = [None] * len(refs)
    for lit in rule.context:
        level = max((order[v] for v in lit.variables() if v not in args), default=-1)
        (ground if level < 0 else checks[level]).append(compile_check(lit))
        if level >= 0 and generators[level] is None and isinstance(lit, Literal) and \
                lit.positive:
            v = refs[level]
            pos = [j for j, a in enumerate(lit.atom.args) if a == v]
            others = tuple((j, a) for j, a in enumerate(lit.atom.args) if a != v)
            generators[level] = (lit.atom.name, len(lit.atom.args), pos[0], others)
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
    return extend_bindings(rule, state, base, limit)


# C901 kept, docs/architecture.md (Code checks): a backtracking search, closures sharing the binding
def extend_bindings(  # noqa: C901
    rule: Rule, state: State, base: Mapping[str, str], limit: int | None = None
) -> list[dict[str, str]]:
    """The covering bindings of ``rule`` that extend ``base``, a binding of its action variables
    to distinct objects (see :func:`covering_bindings`)."""
    comp = _compile(rule)
    for check in comp.ground:
        if not check(state, base):
            return []
    out: list[dict[str, str]] = []
    if not comp.refs:
        return [dict(base)]
    used = set(base.values())
    binding = dict(base)
    rel = state.relations
    n_refs = len(comp.refs)

    def candidates(k: int) -> Iterable[str]:
        gen = comp.generators[k]
        if gen is None:
            return state.objects
        name, arity, j, others = gen
        cands = set()
        for t in rel.get(name, _EMPTY):
            if len(t) != arity:
                continue
            for i, a in others:
                if t[i] != binding.get(a, a):
                    break
            else:
                cands.add(t[j])
        return sorted(cands)

    def extend(k: int) -> bool:
        v = comp.refs[k]
        last = k + 1 == n_refs
        for obj in candidates(k):
            if obj in used:
                continue
            binding[v] = obj
            if all(c(state, binding) for c in comp.checks[k]):
                if last:
                    out.append(dict(binding))
                    if limit is not None and len(out) >= limit:
                        del binding[v]
                        return True
                else:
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
