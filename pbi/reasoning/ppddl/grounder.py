"""Typed PPDDL domain and problem to a ground planning model (:mod:`pbi.reasoning.ground`).

Parameters are bound to objects of their type (``either`` types and type hierarchies included;
pairwise equal bindings allowed, as in PDDL, unless the precondition says ``(not (= ?x ?y))``).
Predicates that no effect mentions are *static* and decided against ``:init`` (a binding whose
static precondition conjuncts fail is dropped as soon as their variables are bound).
Preconditions, ``when`` conditions and the goal are grounded with quantifiers expanded and
static atoms decided (:mod:`pbi.reasoning.ppddl.logic`); ``forall`` effects become the
conjunction of their instances.

A ground action becomes ground rules, one per *case*: a case picks one cube of the
precondition's disjoint cubes and, for every dynamic ``when`` condition C_i of the effect, one
cube of C_i (C_i holds) or of ¬C_i (it does not; for a conjunction l_1 ∧ … ∧ l_m these are
¬l_1, l_1 ∧ ¬l_2, …). Its context is the union of the chosen cubes (contradictory unions are
dropped), and its outcome distribution follows from the effect tree with the conditions'
truth fixed: ``and`` combines independent parts (union of adds and deletes, sum of rewards),
``probabilistic`` mixes its branches (the remainder is "no effect"; nesting allowed). Cases
whose every outcome changes nothing are dropped (the action is then inapplicable there, which
changes nothing either). The cases of one action exclude each other, so the model is
``exclusive``. Ground rules that cannot hold in any state reachable from ``:init`` (relaxed
reachability) are pruned. An atom both added and deleted ends up true.

Rewards: ``increase``/``decrease`` of ``(reward)`` (and increases of ``(total-cost)``, as
costs) are kept per outcome (:attr:`GroundOutcome.reward`); ``:goal-reward`` and ``:metric``
are kept in the :class:`GroundProblem`.
"""

from __future__ import annotations

import itertools
import logging
from collections.abc import Iterator
from dataclasses import dataclass
from fractions import Fraction

from pbi.errors import InputError
from pbi.reasoning.ground import GroundModel, GroundOutcome, GroundRule, relaxed_reachable_rules
from pbi.reasoning.ppddl.logic import (
    FALSE,
    TRUE,
    Context,
    Cube,
    GroundFormula,
    cubes,
    expand,
    ground,
    negation,
)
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

GAtom = tuple[str, ...]  # (pred, object, ...)
GoalCube = tuple[tuple[int, ...], tuple[int, ...]]  # atoms that must hold, that must not


@dataclass(frozen=True)
class GroundProblem:
    """A PPDDL problem grounded: the model, the initial exact state and the goal as disjoint
    cubes (no cube: the goal can never hold)."""

    model: GroundModel
    initial: int
    goal: tuple[GoalCube, ...]
    name: str
    goal_reward: float | None = None
    metric: str | None = None

    @property
    def goal_possible(self) -> bool:
        return bool(self.goal)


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
    elif isinstance(e, When | ForallEffect):
        _effect_predicates(e.effect, acc)


def _static_conjuncts(f: Formula) -> list[tuple[bool, Atom | Equal]]:
    """The top-level conjuncts of ``f`` that are (negated) atoms or equalities."""
    if isinstance(f, And):
        return [c for y in f.items for c in _static_conjuncts(y)]
    if isinstance(f, Not) and isinstance(f.body, Atom | Equal):
        return [(False, f.body)]
    if isinstance(f, Atom | Equal):
        return [(True, f)]
    return []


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
        self.ctx = Context(self.objects_of, self.is_static, self.problem.init.__contains__,
                           self.atom, domain.path)
        for fact in sorted(problem.init):
            if fact[0] in self.dynamic:
                self.atom(fact)
        self.goal = ground(problem.goal, {}, self.ctx)

    def atom(self, a: GAtom) -> int:
        i = self.atoms.get(a)
        if i is None:
            i = self.atoms[a] = len(self.atoms)
        return i

    def is_static(self, a: GAtom) -> bool:
        return a[0] not in self.dynamic

    def objects_of(self, types: tuple[str, ...]) -> list[str]:
        allowed = set().union(*(self.subtypes.get(t, {t}) for t in types))
        return sorted(o for o, ot in self.objects.items() if any(t in allowed for t in ot))

    def _holds(self, positive: bool, f: Atom | Equal, binding: dict[str, str]) -> bool:
        if isinstance(f, Equal):
            truth = binding.get(f.left, f.left) == binding.get(f.right, f.right)
        else:
            truth = f.ground(binding) in self.problem.init
        return truth == positive

    def bindings(self, action: Action) -> Iterator[dict[str, str]]:
        """The parameter bindings whose static precondition conjuncts hold."""
        domains = [self.objects_of(t) for _, t in action.parameters]
        static = [(pos, f) for pos, f in _static_conjuncts(action.precondition)
                  if isinstance(f, Equal) or f.pred not in self.dynamic]
        names = [v for v, _ in action.parameters]
        # check each static conjunct as soon as its variables are bound
        last = []
        for _, f in static:
            terms = (f.left, f.right) if isinstance(f, Equal) else f.args
            idx = [names.index(t) for t in terms if t.startswith("?") and t in names]
            last.append(max(idx) if idx else -1)
        binding: dict[str, str] = {}

        def ok_at(k: int) -> bool:
            return all(self._holds(pos, f, binding)
                       for (pos, f), lk in zip(static, last, strict=True) if lk == k)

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


@dataclass(frozen=True)
class _Eff:
    """A ground effect tree: kind in 'and', 'lit', 'prob', 'when', 'reward'."""

    kind: str
    items: tuple = ()
    positive: bool = True
    atom: int = -1
    probs: tuple[Fraction, ...] = ()
    cond: int = -1
    reward: Fraction = Fraction(0)


def _ground_effect(g: _Grounder, e: Effect, binding: dict[str, str],
                   conds: list[GroundFormula]) -> _Eff | None:
    if isinstance(e, EffectAnd):
        items = tuple(x for x in (_ground_effect(g, y, binding, conds) for y in e.items) if x)
        return _Eff("and", items) if items else None
    if isinstance(e, Literal):
        return _Eff("lit", positive=e.positive, atom=g.atom(e.atom.ground(binding)))
    if isinstance(e, Probabilistic):
        return _Eff("prob", tuple(_ground_effect(g, y, binding, conds) for _, y in e.branches),
                    probs=tuple(p for p, _ in e.branches))
    if isinstance(e, When):
        cond = ground(e.condition, binding, g.ctx)
        if cond == FALSE:
            return None
        body = _ground_effect(g, e.effect, binding, conds)
        if body is None or cond == TRUE:
            return body
        if cond not in conds:
            conds.append(cond)
        return _Eff("when", (body,), cond=conds.index(cond))
    if isinstance(e, ForallEffect):
        items = tuple(x for b in expand(e.variables, binding, g.ctx)
                      if (x := _ground_effect(g, e.effect, b, conds)))
        return _Eff("and", items) if items else None
    if isinstance(e, Reward):
        return _Eff("reward", reward=e.amount) if e.amount else None
    raise TypeError(f"not an effect: {e!r}")


Change = tuple[frozenset[int], frozenset[int], Fraction]  # adds, deletes, reward
Dist = dict[Change, Fraction]
NO_CHANGE: Change = (frozenset(), frozenset(), Fraction(0))


def _distribution(e: _Eff | None, truth: tuple[bool, ...]) -> Dist:
    if e is None:
        return {NO_CHANGE: Fraction(1)}
    if e.kind == "lit":
        change = (frozenset([e.atom]), frozenset()) if e.positive else \
            (frozenset(), frozenset([e.atom]))
        return {(*change, Fraction(0)): Fraction(1)}
    if e.kind == "reward":
        return {(frozenset(), frozenset(), e.reward): Fraction(1)}
    if e.kind == "when":
        return _distribution(e.items[0], truth) if truth[e.cond] else {NO_CHANGE: Fraction(1)}
    if e.kind == "prob":
        out: Dist = {}
        rest = Fraction(1)
        for p, item in zip(e.probs, e.items, strict=True):
            rest -= p
            for k, q in _distribution(item, truth).items():
                out[k] = out.get(k, Fraction(0)) + p * q
        if rest > 0:
            out[NO_CHANGE] = out.get(NO_CHANGE, Fraction(0)) + rest
        return out
    out = {NO_CHANGE: Fraction(1)}
    for item in e.items:
        d = _distribution(item, truth)
        nxt: Dist = {}
        for (a1, d1, r1), p1 in out.items():
            for (a2, d2, r2), p2 in d.items():
                k = (a1 | a2, d1 | d2, r1 + r2)
                nxt[k] = nxt.get(k, Fraction(0)) + p1 * p2
        out = nxt
    return out


def _options(cond: GroundFormula, where: str) -> list[tuple[bool, Cube]]:
    """The cases of one ``when`` condition: its cubes (true) and its negation's (false)."""
    yes = cubes(cond, where)
    if len(yes) == 1:  # a conjunction: ¬l_1, l_1 ∧ ¬l_2, … (positive atoms first, sorted)
        pos, neg = yes[0]
        lits = [(True, i) for i in sorted(pos)] + [(False, i) for i in sorted(neg)]
        no = []
        for j, (positive, i) in enumerate(lits):
            p = {k for s, k in lits[:j] if s}
            n = {k for s, k in lits[:j] if not s}
            (n if positive else p).add(i)
            no.append((frozenset(p), frozenset(n)))
    else:
        no = cubes(negation(cond), where)
    return [(True, c) for c in yes] + [(False, c) for c in no]


def _cases(pre: list[Cube], options: list[list[tuple[bool, Cube]]]
           ) -> Iterator[tuple[tuple[bool, ...], frozenset[int], frozenset[int]]]:
    """Disjoint cases: (condition truth tuple, context pos, context neg)."""
    for p_cube in pre:
        for combo in itertools.product(*options):
            truth = tuple(c[0] for c in combo)
            pos = p_cube[0].union(*(c[1][0] for c in combo))
            neg = p_cube[1].union(*(c[1][1] for c in combo))
            if not pos & neg:
                yield truth, pos, neg


def _ground_action(g: _Grounder, action: Action, binding: dict[str, str]) -> list[tuple]:
    where = f"{g.domain.path}:{action.line}"
    pre = cubes(ground(action.precondition, binding, g.ctx), where)
    if not pre:
        return []
    conds: list[GroundFormula] = []
    eff = _ground_effect(g, action.effect, binding, conds)
    options = [_options(c, where) for c in conds]
    n_cases = len(pre)
    for o in options:
        n_cases *= len(o)
    if n_cases > MAX_CASES:
        raise InputError(where, f"action {action.name} splits into {n_cases} condition cases "
                         f"(more than {MAX_CASES})")
    label = f"{action.name}({','.join(binding[v] for v, _ in action.parameters)})"
    out = []
    for truth, pos, neg in _cases(pre, options):
        dist = _distribution(eff, truth)
        if set(dist) == {NO_CHANGE}:
            continue
        outs = tuple(GroundOutcome(float(p), tuple(sorted(a)), tuple(sorted(d - a)), float(r))
                     for (a, d, r), p in sorted(dist.items(), key=lambda kv: -kv[1]) if p > 0)
        out.append((label, tuple(sorted(pos)), tuple(sorted(neg)), outs))
    return out


def _goal_cubes(goal: GroundFormula, where: str) -> tuple[GoalCube, ...]:
    """The goal's disjoint cubes; a conjunction keeps the order in which it was written."""
    lits = [goal] if goal[0] == "lit" else list(goal[1]) if goal[0] == "and" else None
    if lits is not None and all(x[0] == "lit" for x in lits):
        pos = tuple(dict.fromkeys(x[1] for x in lits if x[2]))
        neg = tuple(dict.fromkeys(x[1] for x in lits if not x[2]))
        return () if set(pos) & set(neg) else ((pos, neg),)
    if goal == TRUE:
        return ((), ()),
    return tuple((tuple(sorted(p)), tuple(sorted(n))) for p, n in cubes(goal, where))


def ground_problem(domain: Domain, problem: Problem) -> GroundProblem:
    """Ground a read domain and problem into a :class:`GroundProblem` (see module docs)."""
    g = _Grounder(domain, problem)
    candidates = []  # (action label, pos, neg, outcomes)
    for action in domain.actions:
        for binding in g.bindings(action):
            candidates.extend(_ground_action(g, action, binding))
    goal = _goal_cubes(g.goal, f"{problem.path}:{problem.line}")
    if not goal:
        log.warning("the goal of %s can never hold", problem.name)
    names = [atom_name(a) for a in sorted(g.atoms, key=g.atoms.__getitem__)]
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
    log.info("grounded %s: %d atoms, %d actions, %d ground rules (%d pruned)", problem.name,
             len(names), len(actions), len(rules), len(candidates) - len(kept))
    reward = float(problem.goal_reward) if problem.goal_reward is not None else None
    return GroundProblem(model, initial, goal, problem.name, reward, problem.metric)
