"""Typed PPDDL domain and problem to a ground planning model (:mod:`pbi.reasoning.ground`).

Parameters are bound to objects of their type (pairwise equal bindings allowed, as in PDDL,
unless the precondition says ``(not (= ?x ?y))``); predicates that no effect mentions are
*static* and evaluated against ``:init`` (ground actions whose static preconditions fail are
dropped). A ground action whose effect has conditional parts with dynamic conditions C_1..C_m
is split into ground rules, one per case of a disjoint partition of the condition truth values:
C_i true, or its j-th literal the first one false (¬l_1, l_1∧¬l_2, …). Each case's context is
the precondition conjoined with the case literals, and its outcome distribution the product of
the independent ``probabilistic`` parts. The cases of one action are mutually exclusive, so the
model is ``exclusive``. Ground rules that cannot hold in any state reachable from ``:init`` (by
relaxed reachability) are pruned.

This grounder takes conjunctions of (negated) atoms and equalities in conditions, and
``and``/literals/``probabilistic``/``when`` in effects (reward changes are read and ignored);
other constructs are reported with their file and line.
"""

from __future__ import annotations

import itertools
import logging
from collections.abc import Iterator
from dataclasses import dataclass
from fractions import Fraction

from pbi.errors import InputError
from pbi.reasoning.ground import GroundModel, GroundOutcome, GroundRule, relaxed_reachable_rules
from pbi.reasoning.ppddl.reader import atom_name
from pbi.reasoning.ppddl.syntax import (
    Action,
    And,
    Atom,
    Domain,
    Effect,
    EffectAnd,
    Equal,
    ForallEffect,
    Formula,
    Literal,
    Not,
    Probabilistic,
    Problem,
    Reward,
    When,
)

log = logging.getLogger(__name__)

MAX_CASES = 4096

GAtom = tuple[str, ...]  # (pred, object, ...); ("=", x, y) for an equality
Conjunction = list[tuple[bool, GAtom]]


@dataclass(frozen=True)
class GroundProblem:
    """A PPDDL problem grounded: the model, the initial exact state and the goal literals."""

    model: GroundModel
    initial: int
    goal_pos: tuple[int, ...]
    goal_neg: tuple[int, ...]
    name: str
    goal_possible: bool = True


def _unsupported(path: str, x: Formula | Effect, what: str) -> InputError:
    return InputError(f"{path}:{x.line}", f"'{what}' is not supported here; this grounder "
                      "takes conjunctions of (negated) atoms in conditions and and/not/"
                      "probabilistic/when in effects")


def conjunction(path: str, f: Formula) -> Conjunction:
    """A condition as (positive, atom) pairs."""
    if isinstance(f, And):
        out: Conjunction = []
        for y in f.items:
            out.extend(conjunction(path, y))
        return out
    if isinstance(f, Not):
        body = f.body
        if isinstance(body, Atom):
            return [(False, (body.pred,) + body.args)]
        if isinstance(body, Equal):
            return [(False, ("=", body.left, body.right))]
        raise InputError(f"{path}:{f.line}", "'not' must hold a single atom in this subset")
    if isinstance(f, Atom):
        return [(True, (f.pred,) + f.args)]
    if isinstance(f, Equal):
        return [(True, ("=", f.left, f.right))]
    raise _unsupported(path, f, type(f).__name__.lower())


def _subtypes(domain: Domain) -> dict[str, set[str]]:
    """type → the set of its subtypes (itself included)."""
    out: dict[str, set[str]] = {"object": {"object"}}
    for t in domain.types:
        out.setdefault(t, {t})
    for t in list(domain.types):
        seen: set[str] = set()
        stack = list(domain.types[t])
        while stack:
            p = stack.pop()
            if p in seen:
                continue
            seen.add(p)
            out.setdefault(p, {p}).add(t)
            stack.extend(domain.types.get(p, ()))
        out["object"].add(t)
    return out


def _effect_predicates(e: Effect, acc: set[str]) -> None:
    if isinstance(e, EffectAnd):
        for y in e.items:
            _effect_predicates(y, acc)
    elif isinstance(e, Literal):
        acc.add(e.atom.pred)
    elif isinstance(e, Probabilistic):
        for _, y in e.branches:
            _effect_predicates(y, acc)
    elif isinstance(e, When):
        _effect_predicates(e.effect, acc)
    elif isinstance(e, ForallEffect):
        _effect_predicates(e.effect, acc)


class _Grounder:
    def __init__(self, domain: Domain, problem: Problem) -> None:
        self.domain = domain
        self.problem = problem
        self.dynamic: set[str] = set()
        for a in domain.actions:
            _effect_predicates(a.effect, self.dynamic)
        self.objects: dict[str, tuple[str, ...]] = dict(domain.constants)
        self.objects.update(problem.objects)
        self.subtypes = _subtypes(domain)
        self.atoms: dict[GAtom, int] = {}
        for a in sorted(problem.init):
            if a[0] in self.dynamic:
                self.atom(a)
        for _, a in conjunction(problem.path, problem.goal):
            if a[0] in self.dynamic:
                self.atom(a)

    def atom(self, a: GAtom) -> int:
        i = self.atoms.get(a)
        if i is None:
            i = self.atoms[a] = len(self.atoms)
        return i

    def is_static(self, a: GAtom) -> bool:
        return a[0] == "=" or a[0] not in self.dynamic

    def static_holds(self, positive: bool, a: GAtom) -> bool:
        truth = (a[1] == a[2]) if a[0] == "=" else (a in self.problem.init)
        return truth == positive

    def objects_of(self, types: tuple[str, ...]) -> list[str]:
        allowed = set().union(*(self.subtypes.get(t, {t}) for t in types))
        return sorted(o for o, ot in self.objects.items() if any(t in allowed for t in ot))

    def bindings(self, action: Action) -> Iterator[dict[str, str]]:
        domains = [self.objects_of(t) for _, t in action.parameters]
        pre = conjunction(self.domain.path, action.precondition)
        static = [(pos, a) for pos, a in pre if self.is_static(a)]
        names = [v for v, _ in action.parameters]
        # check each static literal as soon as its variables are bound
        last = []
        for _, a in static:
            idx = [names.index(t) for t in a[1:] if t.startswith("?")]
            last.append(max(idx) if idx else -1)
        binding: dict[str, str] = {}

        def ok_at(k: int) -> bool:
            for (pos, a), lk in zip(static, last, strict=True):
                if lk == k and not self.static_holds(pos, _subst(a, binding)):
                    return False
            return True

        if not ok_at(-1):
            return

        def rec(k: int) -> Iterator[dict[str, str]]:
            if k == len(names):
                yield dict(binding)
                return
            for o in domains[k]:
                binding[names[k]] = o
                if ok_at(k):
                    yield from rec(k + 1)
            binding.pop(names[k], None)

        yield from rec(0)

    def literals(self, cond: Conjunction,
                 binding: dict[str, str]) -> tuple[set[int], set[int]] | None:
        """Ground a condition: None if a static literal fails, else (pos, neg) atom indices."""
        pos: set[int] = set()
        neg: set[int] = set()
        for positive, a in cond:
            g = _subst(a, binding)
            if self.is_static(g):
                if not self.static_holds(positive, g):
                    return None
                continue
            (pos if positive else neg).add(self.atom(g))
        if pos & neg:
            return None
        return pos, neg


def _subst(a: GAtom, binding: dict[str, str]) -> GAtom:
    return (a[0],) + tuple(binding.get(t, t) for t in a[1:])


@dataclass(frozen=True)
class _Eff:
    """A ground effect tree: kind in 'and', 'lit', 'prob', 'when'."""

    kind: str
    items: tuple = ()
    positive: bool = True
    atom: int = -1
    probs: tuple[Fraction, ...] = ()
    cond: int = -1


CondKey = tuple[frozenset[int], frozenset[int]]


def _ground_effect(g: _Grounder, e: Effect, binding: dict[str, str],
                   conds: list[CondKey]) -> _Eff | None:
    if isinstance(e, EffectAnd):
        items = tuple(x for x in (_ground_effect(g, y, binding, conds) for y in e.items) if x)
        return _Eff("and", items) if items else None
    if isinstance(e, Literal):
        return _Eff("lit", positive=e.positive, atom=g.atom(e.atom.ground(binding)))
    if isinstance(e, Probabilistic):
        return _Eff("prob", tuple(_ground_effect(g, y, binding, conds) for _, y in e.branches),
                    probs=tuple(p for p, _ in e.branches))
    if isinstance(e, When):
        lits = g.literals(conjunction(g.domain.path, e.condition), binding)
        if lits is None:
            return None
        body = _ground_effect(g, e.effect, binding, conds)
        if body is None:
            return None
        if not lits[0] and not lits[1]:
            return body
        key = (frozenset(lits[0]), frozenset(lits[1]))
        if key not in conds:
            conds.append(key)
        return _Eff("when", (body,), cond=conds.index(key))
    if isinstance(e, Reward):
        return None
    raise _unsupported(g.domain.path, e, "forall")


Dist = dict[tuple[frozenset[int], frozenset[int]], Fraction]


def _distribution(e: _Eff | None, truth: tuple[bool, ...]) -> Dist:
    empty: tuple[frozenset[int], frozenset[int]] = (frozenset(), frozenset())
    if e is None:
        return {empty: Fraction(1)}
    if e.kind == "lit":
        return {(frozenset([e.atom]), frozenset()) if e.positive
                else (frozenset(), frozenset([e.atom])): Fraction(1)}
    if e.kind == "when":
        return _distribution(e.items[0], truth) if truth[e.cond] else {empty: Fraction(1)}
    if e.kind == "prob":
        out: Dist = {}
        rest = Fraction(1)
        for p, item in zip(e.probs, e.items, strict=True):
            rest -= p
            for k, q in _distribution(item, truth).items():
                out[k] = out.get(k, Fraction(0)) + p * q
        if rest > 0:
            out[empty] = out.get(empty, Fraction(0)) + rest
        return out
    out = {empty: Fraction(1)}
    for item in e.items:
        d = _distribution(item, truth)
        nxt: Dist = {}
        for (a1, d1), p1 in out.items():
            for (a2, d2), p2 in d.items():
                k = (a1 | a2, d1 | d2)
                nxt[k] = nxt.get(k, Fraction(0)) + p1 * p2
        out = nxt
    return out


def _cases(conds: list[CondKey]) -> Iterator[tuple[tuple[bool, ...], frozenset[int],
                                                   frozenset[int]]]:
    """Disjoint cases over the conditions: (truth tuple, extra pos, extra neg)."""
    per_cond = []
    for pos, neg in conds:
        lits = [(True, i) for i in sorted(pos)] + [(False, i) for i in sorted(neg)]
        options = [(True, frozenset(pos), frozenset(neg))]
        for j, (positive, i) in enumerate(lits):
            before = lits[:j]
            p = {k for s, k in before if s}
            n = {k for s, k in before if not s}
            (n if positive else p).add(i)
            options.append((False, frozenset(p), frozenset(n)))
        per_cond.append(options)
    for combo in itertools.product(*per_cond):
        truth = tuple(c[0] for c in combo)
        cpos: frozenset[int] = frozenset().union(*(c[1] for c in combo)) if combo else frozenset()
        cneg: frozenset[int] = frozenset().union(*(c[2] for c in combo)) if combo else frozenset()
        if not cpos & cneg:
            yield truth, cpos, cneg


def ground_problem(domain: Domain, problem: Problem) -> GroundProblem:
    """Ground a read domain and problem into a :class:`GroundProblem` (see module docs)."""
    g = _Grounder(domain, problem)
    candidates = []  # (action name, pos, neg, outcomes)
    for action in domain.actions:
        pre = conjunction(domain.path, action.precondition)
        for binding in g.bindings(action):
            lits = g.literals(pre, binding)
            if lits is None:
                continue
            conds: list[CondKey] = []
            eff = _ground_effect(g, action.effect, binding, conds)
            n_cases = 1
            for pos, neg in conds:
                n_cases *= 1 + len(pos) + len(neg)
            if n_cases > MAX_CASES:
                raise InputError(f"{domain.path}:{action.line}", f"action {action.name} splits "
                                 f"into {n_cases} condition cases (more than {MAX_CASES})")
            label = f"{action.name}({','.join(binding[v] for v, _ in action.parameters)})"
            for truth, cpos, cneg in _cases(conds):
                pos = lits[0] | cpos
                neg = lits[1] | cneg
                if pos & neg:
                    continue
                dist = _distribution(eff, truth)
                outs = tuple(GroundOutcome(float(p), tuple(sorted(a)), tuple(sorted(d - a)))
                             for (a, d), p in sorted(dist.items(), key=lambda kv: -kv[1]) if p > 0)
                candidates.append((label, tuple(sorted(pos)), tuple(sorted(neg)), outs))
    atoms = sorted(g.atoms, key=g.atoms.get)
    names = [atom_name(a) for a in atoms]
    initial = 0
    for a in problem.init:
        if a in g.atoms:
            initial |= 1 << g.atoms[a]
    keep = relaxed_reachable_rules(len(names), [(c[1], c[2], c[3]) for c in candidates], initial)
    kept = [c for c, k in zip(candidates, keep, strict=True) if k]
    actions = sorted({c[0] for c in kept})
    aidx = {a: i for i, a in enumerate(actions)}
    kept.sort(key=lambda c: aidx[c[0]])
    rules = tuple(GroundRule(aidx[c[0]], c[1], c[2], c[3], 0.0, k, c[0])
                  for k, c in enumerate(kept))
    model = GroundModel(objects=tuple(sorted(g.objects)), atoms=tuple(names), derived=(),
                        actions=tuple(actions), rules=rules, default_p_noise=0.0, exclusive=True)
    gpos: list[int] = []
    gneg: list[int] = []
    possible = True
    for positive, a in conjunction(problem.path, problem.goal):
        if g.is_static(a):
            if not g.static_holds(positive, a):
                log.warning("goal literal %s can never hold", atom_name(a))
                possible = False
            continue
        (gpos if positive else gneg).append(g.atoms[a])
    log.info("grounded %s: %d atoms, %d actions, %d ground rules (%d pruned)", problem.name,
             len(names), len(actions), len(rules), len(candidates) - len(kept))
    return GroundProblem(model, initial, tuple(gpos), tuple(gneg), problem.name, possible)
