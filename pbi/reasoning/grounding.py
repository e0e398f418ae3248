"""Grounding NID rules over a relational state into a :class:`~pbi.reasoning.ground.GroundModel`.

Every rule is bound over the state's objects (all variables pairwise distinct, as the rules
format says) by backtracking, deciding each context literal as soon as its variables are
bound. A predicate or function that no rule's outcome changes is *static*: its literals are
decided against the current state while binding (a binding whose static literal fails is
dropped at once; one that holds is removed from the context). ``size``/``colour`` comparisons
are static; the derived symbols are static exactly when what they are defined from is
(clear/above/height from ``on``, inhandNil from ``inhand``), and dynamic ones become derived
literals of the model. Ground rules that no state reachable from the current one can satisfy
(relaxed reachability, :func:`pbi.reasoning.ground.relaxed_reachable_rules`) are pruned too.

Caching (:class:`GroundingCache`, owned by its user: each planner has one). The binding search
depends only on the rules, the objects, the static facts and values and the extra literals, so
it is kept per such key (a planning episode binds once); the reachability pruning is redone for
every state, and a model with the same surviving rules is reused, so that what a planner
computes per model (its :class:`~pbi.reasoning.ground.ModelCache`) is reused too. Compiled
goals are kept per model.
"""

from __future__ import annotations

import logging
from collections import OrderedDict
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import NamedTuple

from pbi.errors import InputError
from pbi.reasoning.goals import Goal, GroundGoal, compile_goal
from pbi.reasoning.ground import (
    Derived,
    GroundModel,
    GroundOutcome,
    GroundRule,
    OnRelation,
    reach_from_masks,
    rule_reach_masks,
)
from pbi.symbols.literal import Atom, Comparison, Literal
from pbi.symbols.rules import Rule, RuleSet
from pbi.symbols.state import DERIVED_FUNCTIONS, DERIVED_PREDICATES, State

log = logging.getLogger(__name__)

CACHE_SIZE = 16
MODELS_PER_BINDING = 64


class Candidate(NamedTuple):
    """A ground instance of a rule before pruning; ``pos``/``neg`` hold atom indices and, for
    derived literals, ``-1 - k`` for the k-th derived literal (numbered once the atoms are)."""

    action: str
    group: int
    pos: tuple[int, ...]
    neg: tuple[int, ...]
    outcomes: tuple[GroundOutcome, ...]
    p_noise: float
    label: str


class _Registry:
    """Atoms and derived literals of a model under construction."""

    def __init__(self, state: State, dynamic: set[str]) -> None:
        self.state = state
        self.objects = state.objects
        self.obj = {o: i for i, o in enumerate(self.objects)}
        self.dynamic = dynamic
        self.atoms: dict[str, int] = {}
        self.derived: dict[str, int] = {}
        self.derived_specs: list[Derived] = []

    def atom(self, a: Atom) -> int:
        key = str(a)
        i = self.atoms.get(key)
        if i is None:
            i = self.atoms[key] = len(self.atoms)
        return i

    def derived_literal(self, name: str, spec_fn: Callable[[], Derived]) -> int:
        i = self.derived.get(name)
        if i is None:
            i = self.derived[name] = len(self.derived_specs)
            self.derived_specs.append(spec_fn())
        return -1 - i  # derived literals are numbered after the atoms once those are known

    def all_on_atoms(self) -> None:
        for x in self.objects:
            for y in self.objects:
                if x != y:
                    self.atom(Atom("on", (x, y)))

    def is_static(self, name: str) -> bool:
        if name in ("clear", "above", "height"):
            return "on" not in self.dynamic
        if name == "inhandNil":
            return "inhand" not in self.dynamic
        return name not in self.dynamic

    def literal(self, lit: Literal | Comparison) -> tuple[int, bool] | bool:
        """A ground literal as (index, positive), or its truth value when it is static."""
        atom = lit.term if isinstance(lit, Comparison) else lit.atom
        if self.is_static(atom.name):
            return self.state.holds(lit)
        if isinstance(lit, Comparison):
            if atom.name != "height":
                return self.state.holds(lit)
            x = atom.args[0]
            if x not in self.obj:
                return False
            self.all_on_atoms()
            name = str(lit)
            return self.derived_literal(name, lambda: Derived(
                name, "height", x=self.obj[x], op=lit.op, value=lit.value)), True
        name = atom.name
        if name == "clear":
            x = atom.args[0]
            atoms = tuple(self.atom(Atom("on", (y, x))) for y in self.objects if y != x)
            return self.derived_literal(str(atom), lambda: Derived(str(atom), "none", atoms)), \
                lit.positive
        if name == "inhandNil":
            atoms = tuple(self.atom(Atom("inhand", (y,))) for y in self.objects)
            return self.derived_literal(str(atom), lambda: Derived(str(atom), "none", atoms)), \
                lit.positive
        if name == "above":
            x, y = atom.args
            self.all_on_atoms()
            return self.derived_literal(str(atom), lambda: Derived(
                str(atom), "above", x=self.obj[x], y=self.obj[y])), lit.positive
        return self.atom(atom), lit.positive


# C901 kept, docs/architecture.md (Code checks): a backtracking search, closures sharing the binding
def _ground_one(reg: _Registry, g: int, rule: Rule, objects: tuple[str, ...]) -> list[Candidate]:  # noqa: C901
    """All ground instances of one rule (pairwise distinct objects), static literals decided."""
    variables = rule.variables()
    level = {v: k for k, v in enumerate(variables)}
    per_level: list[list[Literal | Comparison]] = [[] for _ in range(len(variables) + 1)]
    for lit in rule.context:
        per_level[max((level[v] + 1 for v in lit.variables()), default=0)].append(lit)
    for o in rule.outcomes:
        for c in o.changes:
            for v in c.variables():
                if v not in level:
                    raise InputError("rules", f"rule {g}: outcome change {c} uses {v}, which "
                                     "is neither an action argument nor in the context")
    binding: dict[str, str] = {}
    used: set[str] = set()
    out: list[Candidate] = []

    def check(k: int) -> tuple[list[int], list[int]] | None:
        pos: list[int] = []
        neg: list[int] = []
        for lit in per_level[k]:
            res = reg.literal(lit.substitute(binding))
            if res is True:
                continue
            if res is False:
                return None
            (pos if res[1] else neg).append(res[0])
        return pos, neg

    def emit(acc_pos: list[int], acc_neg: list[int]) -> None:
        outs = []
        for o in rule.outcomes:
            add = {reg.atom(c.atom.substitute(binding)) for c in o.changes if c.positive}
            dele = {reg.atom(c.atom.substitute(binding)) for c in o.changes if not c.positive}
            outs.append(GroundOutcome(o.p, tuple(sorted(add)), tuple(sorted(dele - add))))
        label = f"rule {g} " + ",".join(f"{v}={binding[v]}" for v in variables)
        out.append(Candidate(str(rule.action.substitute(binding)), g, tuple(acc_pos),
                             tuple(acc_neg), tuple(outs), rule.p_noise, label))

    def rec(k: int, acc_pos: list[int], acc_neg: list[int]) -> None:
        if k == len(variables):
            emit(acc_pos, acc_neg)
            return
        v = variables[k]
        for obj in objects:
            if obj in used:
                continue
            binding[v] = obj
            used.add(obj)
            res = check(k + 1)
            if res is not None:
                rec(k + 1, acc_pos + res[0], acc_neg + res[1])
            used.discard(obj)
            del binding[v]

    top = check(0)
    if top is not None:
        rec(0, top[0], top[1])
    return out


def dynamic_predicates(rules: RuleSet) -> frozenset[str]:
    """The predicates some rule's outcome changes (an outcome naming a derived symbol is an
    error)."""
    dynamic: set[str] = set()
    for r in rules.rules:
        for o in r.outcomes:
            for c in o.changes:
                if c.atom.name in DERIVED_PREDICATES or c.atom.name in DERIVED_FUNCTIONS:
                    raise InputError("rules", f"outcome change {c} names a derived symbol")
                dynamic.add(c.atom.name)
    return frozenset(dynamic)


class _Pruning(NamedTuple):
    """The candidates with their derived indices fixed for L atoms, and their reach masks."""

    candidates: list[Candidate]
    masks: list[tuple[int, int, int, int]]


@dataclass
class _Binding:
    """The binding search for one (rules, objects, static facts, values, extra literals)."""

    registry: _Registry
    candidates: list[Candidate]
    pruning: dict[int, _Pruning] = field(default_factory=dict)
    models: dict[tuple, GroundModel] = field(default_factory=dict)
    goals: dict[tuple[int, Goal], GroundGoal] = field(default_factory=dict)


def _bind(rules: RuleSet, state: State, dynamic: frozenset[str],
          extra: tuple[Literal | Comparison, ...]) -> _Binding:
    reg = _Registry(state, set(dynamic))
    candidates: list[Candidate] = []
    for g, rule in enumerate(rules.rules):
        candidates.extend(_ground_one(reg, g, rule, state.objects))
    for lit in extra:
        reg.literal(lit)
    return _Binding(reg, candidates)


def _prune_masks(binding: _Binding, L: int) -> _Pruning:
    def fix(i: int) -> int:
        return L + (-1 - i) if i < 0 else i

    fixed = []
    for c in binding.candidates:
        pos = tuple(sorted(set(map(fix, c.pos))))
        neg = tuple(sorted(set(map(fix, c.neg))))
        if set(pos) & set(neg):
            continue
        fixed.append(c._replace(pos=pos, neg=neg))
    return _Pruning(fixed, rule_reach_masks(L, [(c.pos, c.neg, c.outcomes) for c in fixed]))


class GroundingCache:
    """Grounds NID rules over states, reusing the binding search and the models (see the
    module docstring); ``size`` binding searches are kept (least recently used first out).
    A state with beliefs grounds with its uncertain atoms as atoms of the model (their
    predicates are treated as changeable), so that a planner can start from their marginals;
    the bits returned are the state's facts."""

    def __init__(self, size: int = CACHE_SIZE) -> None:
        self.size = size
        self._bindings: OrderedDict[tuple, _Binding] = OrderedDict()
        self._by_model: dict[int, _Binding] = {}

    def ground(self, rules: RuleSet, state: State,
               extra_literals: Iterable[Literal | Comparison] = ()) -> tuple[GroundModel, int]:
        """The model of ``rules`` over ``state`` and the state's bits; ``extra_literals``
        (ground) are registered in the model too, so that a goal can refer to them."""
        # predicates with uncertain atoms (beliefs, facts about objects that may not exist)
        # are model atoms with their marginals, like those the rules change
        uncertain = frozenset(a.name for a in state.beliefs) | frozenset(
            a.name for a in state.facts if any(x in state.presence for x in a.args))
        dynamic = dynamic_predicates(rules) | uncertain
        extra = tuple(extra_literals)
        static = frozenset(a for a in state.facts if a.name not in dynamic)
        key = (rules, state.objects, static, state.values, extra, uncertain)
        entry = self._bindings.get(key)
        if entry is None:
            entry = self._bindings[key] = _bind(rules, state, dynamic, extra)
            while len(self._bindings) > self.size:
                _, old = self._bindings.popitem(last=False)
                for m in old.models.values():
                    self._by_model.pop(id(m), None)
        else:
            self._bindings.move_to_end(key)
        reg = entry.registry
        index = dict(reg.atoms)
        for a in sorted(state.facts | set(state.beliefs), key=str):
            if a.name in dynamic and str(a) not in index:
                index[str(a)] = len(index)
        L = len(index)
        pruning = entry.pruning.get(L)
        if pruning is None:
            pruning = entry.pruning[L] = _prune_masks(entry, L)
        bits = 0
        for a in state.facts:
            i = index.get(str(a))
            if i is not None:
                bits |= 1 << i
        maybe = 0
        for a in state.beliefs:
            maybe |= 1 << index[str(a)]
        for a in state.facts:
            if any(x in state.presence for x in a.args):
                maybe |= 1 << index[str(a)]
        keep = tuple(reach_from_masks(pruning.masks, L, bits, maybe))
        mkey = (tuple(sorted(index, key=index.__getitem__)), keep)
        model = entry.models.get(mkey)
        if model is None:
            model = _build_model(rules, state.objects, reg, index, pruning.candidates, keep)
            if len(entry.models) > MODELS_PER_BINDING:
                for m in entry.models.values():
                    self._by_model.pop(id(m), None)
                entry.models.clear()
                entry.goals.clear()
            entry.models[mkey] = model
            self._by_model[id(model)] = entry
        return model, bits

    def compile_goal(self, goal: Goal, model: GroundModel, state: State) -> GroundGoal:
        """:func:`pbi.reasoning.goals.compile_goal`, kept per model: a model of this cache is
        only reused for states with the same static facts and values, which are all a compiled
        goal depends on besides the model."""
        entry = self._by_model.get(id(model))
        if entry is None or all(m is not model for m in entry.models.values()):
            return compile_goal(goal, model, state)
        key = (id(model), goal)
        compiled = entry.goals.get(key)
        if compiled is None:
            compiled = entry.goals[key] = compile_goal(goal, model, state)
        return compiled


def ground_rules(rules: RuleSet, state: State,
                 extra_literals: Iterable[Literal | Comparison] = (),
                 cache: GroundingCache | None = None) -> tuple[GroundModel, int]:
    """Ground ``rules`` over the objects of ``state``; returns the model and the state's bits.

    ``extra_literals`` (ground) are registered in the model too, so that a goal can refer to
    them (see :func:`pbi.reasoning.goals.compile_goal`). Without a ``cache`` nothing is kept
    between calls.
    """
    return (cache or GroundingCache(size=1)).ground(rules, state, extra_literals)


def _build_model(rules: RuleSet, objects: tuple[str, ...], reg: _Registry,
                 index: dict[str, int], fixed: list[Candidate],
                 keep: tuple[bool, ...]) -> GroundModel:
    L = len(index)
    kept = [c for c, k in zip(fixed, keep, strict=True) if k]
    atoms = tuple(sorted(index, key=index.__getitem__))
    actions = sorted({c.action for c in kept})
    aidx = {a: i for i, a in enumerate(actions)}
    kept.sort(key=lambda c: aidx[c.action])
    grules = tuple(GroundRule(aidx[c.action], c.pos, c.neg, c.outcomes, c.p_noise, c.group,
                              c.label) for c in kept)
    trip = []
    for text, i in index.items():
        if text.startswith("on("):
            x, y = text[3:-1].split(",")
            if x in reg.obj and y in reg.obj:
                trip.append((i, reg.obj[x], reg.obj[y]))
    on = OnRelation(tuple(t[0] for t in trip), tuple(t[1] for t in trip),
                    tuple(t[2] for t in trip))
    model = GroundModel(objects=objects, atoms=atoms, derived=tuple(reg.derived_specs),
                        actions=tuple(actions), rules=grules,
                        default_p_noise=rules.default_p_noise, exclusive=False, on=on)
    log.debug("grounded %d rules over %d objects: %d atoms, %d derived, %d actions, "
              "%d ground rules (%d pruned)", len(rules.rules), len(objects), L,
              len(reg.derived_specs), len(actions), len(grules), len(fixed) - len(kept))
    return model
