"""The ground planning model: ground rules over a fixed set of objects, indexed by action.

Every planner in :mod:`pbi.reasoning` (PRADA, A-PRADA, UCT, SST, value iteration) works on a
:class:`GroundModel`, whatever it was built from: NID rules grounded over a relational state
(:func:`pbi.reasoning.grounding.ground_rules`) or a PPDDL domain and problem
(:func:`pbi.reasoning.ppddl.ground_problem`).

Literal space
-------------
The model numbers its *primitive ground atoms* ``0 .. L-1`` (``on(a,b)``, ``inhand(a)``, …; the
state variables) and its *derived ground literals* ``L .. L+D-1`` (``clear(a)``, ``inhandNil()``,
``above(a,b)``, ``height(a)<2``), which are functions of the primitive atoms:

- ``none`` (clear, inhandNil): true iff none of a set of atoms holds
  (clear(x) ≡ ¬∃y on(y,x); inhandNil() ≡ ¬∃x inhand(x));
- ``above(x,y)``: the transitive closure of ``on``;
- ``height(x) op k``: a comparison of height(x) = #{y : above(x,y)} with an integer.

An exact state is a Python ``int`` used as a bit set over the primitive atoms (bit i set iff atom
i holds, closed world).

Ground rules
------------
A ground rule r has a ground action a(r), a context given as literal indices that must hold
(``pos``) and must not hold (``neg``; derived literals may appear in both), outcomes o with
probability p_o and add/delete sets, and a noise probability p_noise,r with Σ_o p_o + p_noise = 1.
Rules carry the ``group`` of the rule they were grounded from. In an exact state s, rule group g
*covers* action a when exactly one of its ground rules for a holds in s (a deictic reference must
resolve to exactly one object); if exactly one group covers a, its holding ground rule applies,
otherwise the default rule does (no change, with noise p_noise,default). This is the semantics
of pbi's rules format, grounded. The successor of s under outcome o is (s ∖ del_o) ∪ add_o (an
atom both added and deleted ends up true, as in PDDL).

Grounding NID rules (:func:`ground_rules`)
------------------------------------------
Every rule is bound over the state's objects (all variables pairwise distinct, as the rules
format says). A predicate or function that no rule's outcome changes is *static*: its literals
are decided against the current state while binding (a binding whose static literal fails is
dropped at once; one that holds is removed from the context). ``size``/``colour`` comparisons are
static; the derived symbols are static exactly when what they are defined from is
(clear/above/height from ``on``, inhandNil from ``inhand``), and dynamic ones become derived
literals of the model. Ground rules that no state reachable from the current one can satisfy
(relaxed reachability, :func:`relaxed_reachable_rules`) are pruned too.

For planning the noise outcome is modelled as *no change*; the symbolic simulator uses its own
noise model for the world (see :mod:`pbi.reasoning.simulator`), and PRADA spreads a small mass
over the changeable literals (see :mod:`pbi.reasoning.prada`).

``exclusive`` marks models whose ground rules of one action have mutually exclusive contexts
by construction (PPDDL actions split by the conditions of their ``when`` effects); PRADA then
uses P(r applies) = φ_r instead of φ_r·Π_{r'≠r}(1 − φ_r').
"""

from __future__ import annotations

import logging
from collections import OrderedDict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from pbi.errors import InputError
from pbi.symbols.literal import Atom, Comparison, Literal
from pbi.symbols.rules import RuleSet
from pbi.symbols.state import DERIVED_FUNCTIONS, DERIVED_PREDICATES, State

log = logging.getLogger(__name__)

COMPARISON_OPS = ("=", "!=", "<", "<=", ">", ">=")


def compare(v: int, op: str, k: int) -> bool:
    """``v op k`` for the comparison operators of the rules format."""
    if op == "=":
        return v == k
    if op == "!=":
        return v != k
    if op == "<":
        return v < k
    if op == "<=":
        return v <= k
    if op == ">":
        return v > k
    if op == ">=":
        return v >= k
    raise ValueError(f"unknown comparison operator {op!r}")


@dataclass(frozen=True)
class GroundOutcome:
    """One outcome of a ground rule: probability p and the atoms it adds and deletes."""

    p: float
    add: tuple[int, ...]
    delete: tuple[int, ...]


@dataclass(frozen=True)
class GroundRule:
    """A ground rule; ``pos``/``neg`` index the model's literal space (atoms, then derived)."""

    action: int
    pos: tuple[int, ...]
    neg: tuple[int, ...]
    outcomes: tuple[GroundOutcome, ...]
    p_noise: float
    group: int
    label: str = ""


@dataclass(frozen=True)
class Derived:
    """A derived ground literal.

    kind ``none``: holds iff none of ``atoms`` holds; ``above``: above(x, y) with x, y object
    indices; ``height``: height(x) ``op`` ``value``.
    """

    name: str
    kind: str
    atoms: tuple[int, ...] = ()
    x: int = -1
    y: int = -1
    op: str = ""
    value: int = 0


@dataclass(frozen=True)
class OnRelation:
    """Where the primitive ``on`` atoms are: atom index, upper object, lower object."""

    atom: tuple[int, ...] = ()
    upper: tuple[int, ...] = ()
    lower: tuple[int, ...] = ()


@dataclass
class _RuleMasks:
    pos: int
    neg: int
    dpos: tuple[int, ...]
    dneg: tuple[int, ...]
    add: tuple[int, ...]
    delete: tuple[int, ...]


@dataclass(frozen=True)
class GroundModel:
    """Ground rules over ``objects``, indexed by action (see the module docstring)."""

    objects: tuple[str, ...]
    atoms: tuple[str, ...]
    derived: tuple[Derived, ...]
    actions: tuple[str, ...]
    rules: tuple[GroundRule, ...]
    default_p_noise: float = 0.0
    exclusive: bool = False
    on: OnRelation = field(default_factory=OnRelation)
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        index = {name: i for i, name in enumerate(self.atoms)}
        if len(index) != len(self.atoms):
            raise ValueError("duplicate atom names in a ground model")
        by_action: list[list[int]] = [[] for _ in self.actions]
        L = len(self.atoms)
        masks = []
        for k, r in enumerate(self.rules):
            by_action[r.action].append(k)
            pos = sum(1 << i for i in r.pos if i < L)
            neg = sum(1 << i for i in r.neg if i < L)
            masks.append(_RuleMasks(
                pos, neg, tuple(i - L for i in r.pos if i >= L),
                tuple(i - L for i in r.neg if i >= L),
                tuple(sum(1 << i for i in o.add) for o in r.outcomes),
                tuple(sum(1 << i for i in o.delete) for o in r.outcomes)))
        object.__setattr__(self, "_index", index)
        object.__setattr__(self, "_by_action", tuple(tuple(v) for v in by_action))
        object.__setattr__(self, "_masks", tuple(masks))
        object.__setattr__(self, "_none_masks", tuple(
            sum(1 << i for i in d.atoms) if d.kind == "none" else 0 for d in self.derived))
        object.__setattr__(self, "_action_index", {a: i for i, a in enumerate(self.actions)})

    # ---- names and encodings -------------------------------------------------------------
    @property
    def n_atoms(self) -> int:
        return len(self.atoms)

    @property
    def n_literals(self) -> int:
        """Atoms plus derived literals."""
        return len(self.atoms) + len(self.derived)

    def literal_name(self, i: int) -> str:
        L = len(self.atoms)
        return self.atoms[i] if i < L else self.derived[i - L].name

    def atom_index(self, name: str) -> int | None:
        return self._index.get(name)

    def literal_index(self, name: str) -> int | None:
        """Index of an atom or derived literal by its text (``on(a,b)``, ``clear(a)``)."""
        i = self._index.get(name)
        if i is not None:
            return i
        for k, d in enumerate(self.derived):
            if d.name == name:
                return len(self.atoms) + k
        return None

    def action_index(self, name: str) -> int | None:
        return self._action_index.get(name)

    def rules_of(self, action: int) -> tuple[int, ...]:
        """Indices of the ground rules of ``action``."""
        return self._by_action[action]

    def encode(self, facts: Iterable[str]) -> int:
        """The exact state (bit set) in which exactly the known atoms among ``facts`` hold."""
        bits = 0
        for f in facts:
            i = self._index.get(f)
            if i is not None:
                bits |= 1 << i
        return bits

    def decode(self, bits: int) -> frozenset[str]:
        return frozenset(a for i, a in enumerate(self.atoms) if bits >> i & 1)

    def vector(self, bits: int) -> np.ndarray:
        """The exact state as a 0/1 vector of shape (L,)."""
        return np.array([(bits >> i) & 1 for i in range(len(self.atoms))], dtype=float)

    # ---- exact semantics -----------------------------------------------------------------
    def _above_sets(self, bits: int) -> list[set[int]]:
        n = len(self.objects)
        below: list[list[int]] = [[] for _ in range(n)]
        for a, x, y in zip(self.on.atom, self.on.upper, self.on.lower, strict=True):
            if bits >> a & 1:
                below[x].append(y)
        result: list[set[int]] = []
        for x in range(n):
            seen: set[int] = set()
            stack = list(below[x])
            while stack:
                y = stack.pop()
                if y not in seen:
                    seen.add(y)
                    stack.extend(below[y])
            result.append(seen)
        return result

    def derived_holds(self, bits: int, d: int) -> bool:
        """Whether derived literal ``d`` (0-based among the derived) holds in ``bits``."""
        spec = self.derived[d]
        if spec.kind == "none":
            return bits & self._none_masks[d] == 0
        above = self._above_sets(bits)
        if spec.kind == "above":
            return spec.y in above[spec.x]
        if spec.kind == "height":
            return compare(len(above[spec.x]), spec.op, spec.value)
        raise ValueError(f"unknown derived kind {spec.kind!r}")

    def literal_holds(self, bits: int, i: int) -> bool:
        L = len(self.atoms)
        return bool(bits >> i & 1) if i < L else self.derived_holds(bits, i - L)

    def rule_holds(self, bits: int, r: int) -> bool:
        m = self._masks[r]
        if bits & m.pos != m.pos or bits & m.neg:
            return False
        return all(self.derived_holds(bits, d) for d in m.dpos) and not any(
            self.derived_holds(bits, d) for d in m.dneg)

    def covering(self, bits: int, action: int) -> int | None:
        """The ground rule that applies to ``action`` in ``bits``, or None (default rule)."""
        counts: dict[int, list[int]] = {}
        for r in self._by_action[action]:
            if self.rule_holds(bits, r):
                counts.setdefault(self.rules[r].group, []).append(r)
        covering = [rs[0] for rs in counts.values() if len(rs) == 1]
        return covering[0] if len(covering) == 1 else None

    def applicable(self, bits: int) -> list[int]:
        """Actions that some ground rule covers in ``bits`` (the others do nothing useful)."""
        return [a for a in range(len(self.actions)) if self.covering(bits, a) is not None]

    def successor(self, bits: int, rule: int, outcome: int) -> int:
        m = self._masks[rule]
        return (bits & ~m.delete[outcome]) | m.add[outcome]

    def outcomes(self, bits: int, action: int) -> list[tuple[float, int]]:
        """P(s'|s, a) as (probability, s') pairs with distinct s'; noise counted as no change."""
        key = (bits, action)
        cache = self._cache.setdefault("outcomes", {})
        hit = cache.get(key)
        if hit is not None:
            return hit
        r = self.covering(bits, action)
        dist: dict[int, float] = {}
        if r is None:
            dist[bits] = 1.0
        else:
            rule = self.rules[r]
            for k, o in enumerate(rule.outcomes):
                s2 = self.successor(bits, r, k)
                dist[s2] = dist.get(s2, 0.0) + o.p
            if rule.p_noise > 0:
                dist[bits] = dist.get(bits, 0.0) + rule.p_noise
        result = [(p, s) for s, p in dist.items() if p > 0]
        if len(cache) > 200_000:
            cache.clear()
        cache[key] = result
        return result

    def sample(self, bits: int, action: int, rng: np.random.Generator) -> int:
        """A successor drawn from :meth:`outcomes`."""
        dist = self.outcomes(bits, action)
        if len(dist) == 1:
            return dist[0][1]
        u = rng.random() * sum(p for p, _ in dist)
        acc = 0.0
        for p, s in dist:
            acc += p
            if u < acc:
                return s
        return dist[-1][1]

    def dynamic_atoms(self) -> np.ndarray:
        """Boolean mask (L,): atoms that some outcome adds or deletes."""
        mask = np.zeros(len(self.atoms), dtype=bool)
        for r in self.rules:
            for o in r.outcomes:
                mask[list(o.add)] = True
                mask[list(o.delete)] = True
        return mask


def relaxed_reachable_rules(
    n_atoms: int,
    rules: Sequence[tuple[Sequence[int], Sequence[int], Sequence[GroundOutcome]]],
    initial: int,
) -> list[bool]:
    """Which rules may ever hold, by a relaxed (delete-free, both-polarities) reachability.

    Starting from the atoms true (R⁺) and false (R⁻) in the initial state, a rule may hold when
    its primitive ``pos`` ⊆ R⁺ and ``neg`` ⊆ R⁻ (derived literals are assumed possible); its
    outcomes then add their add sets to R⁺ and delete sets to R⁻. Iterated to the fixpoint. A
    rule never marked can hold in no state reachable from ``initial``, so it may be pruned.
    """
    return _reach(_reach_masks(n_atoms, rules), n_atoms, initial)


def _reach_masks(n_atoms: int, rules) -> list[tuple[int, int, int, int]]:
    masks = []
    for pos, neg, outs in rules:
        pm = sum(1 << i for i in pos if i < n_atoms)
        nm = sum(1 << i for i in neg if i < n_atoms)
        am = 0
        dm = 0
        for o in outs:
            am |= sum(1 << i for i in o.add)
            dm |= sum(1 << i for i in o.delete)
        masks.append((pm, nm, am, dm))
    return masks


def _reach(masks, n_atoms: int, initial: int) -> list[bool]:
    full = (1 << n_atoms) - 1
    can_true = initial
    can_false = full & ~initial
    marked = [False] * len(masks)
    changed = True
    while changed:
        changed = False
        for k, (pm, nm, am, dm) in enumerate(masks):
            if marked[k] or can_true & pm != pm or can_false & nm != nm:
                continue
            marked[k] = True
            can_true |= am
            can_false |= dm
            changed = True
    return marked


class _Registry:
    """Atoms and derived literals of a model under construction."""

    def __init__(self, state: State, dynamic: set[str]):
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

    def derived_literal(self, name: str, spec_fn) -> int:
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


def _ground_one(reg: _Registry, g: int, rule, objects: tuple[str, ...]) -> list[tuple]:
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
    out: list[tuple] = []

    def check(k: int) -> tuple[list, list] | None:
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
        out.append((str(rule.action.substitute(binding)), g, tuple(acc_pos), tuple(acc_neg),
                    tuple(outs), rule.p_noise, label))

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


_GROUNDING_CACHE: OrderedDict = OrderedDict()
_CACHE_SIZE = 16


def _dynamic_predicates(rules: RuleSet) -> frozenset[str]:
    dynamic: set[str] = set()
    for r in rules.rules:
        for o in r.outcomes:
            for c in o.changes:
                if c.atom.name in DERIVED_PREDICATES or c.atom.name in DERIVED_FUNCTIONS:
                    raise InputError("rules", f"outcome change {c} names a derived symbol")
                dynamic.add(c.atom.name)
    return frozenset(dynamic)


def ground_rules(rules: RuleSet, state: State,
                 extra_literals: Iterable[Literal | Comparison] = ()) -> tuple[GroundModel, int]:
    """Ground ``rules`` over the objects of ``state``; returns the model and the state's bits.

    ``extra_literals`` (ground) are registered in the model too, so that a goal can refer to
    them (see :func:`pbi.reasoning.goals.compile_goal`). The binding search depends only on the
    rules, the objects and the static facts and values, so it is cached across calls (a
    planning episode grounds once); the reachability pruning is redone for every state, and a
    model with the same surviving rules is reused (with its planners' caches).
    """
    dynamic = _dynamic_predicates(rules)
    extra = tuple(extra_literals)
    static = frozenset(a for a in state.facts if a.name not in dynamic)
    key = (rules, state.objects, static, state.values, extra)
    entry = _GROUNDING_CACHE.get(key)
    if entry is None:
        reg = _Registry(state, set(dynamic))
        candidates = []  # (action text, group, pos, neg, outcomes, p_noise, label)
        for g, rule in enumerate(rules.rules):
            candidates.extend(_ground_one(reg, g, rule, state.objects))
        for lit in extra:
            reg.literal(lit)
        entry = {"reg": reg, "candidates": candidates, "fixed": {}, "models": {}}
        _GROUNDING_CACHE[key] = entry
        while len(_GROUNDING_CACHE) > _CACHE_SIZE:
            _GROUNDING_CACHE.popitem(last=False)
    else:
        _GROUNDING_CACHE.move_to_end(key)
    reg = entry["reg"]
    index = dict(reg.atoms)
    for a in sorted(state.facts, key=str):
        if a.name in dynamic and str(a) not in index:
            index[str(a)] = len(index)
    L = len(index)
    fixed_entry = entry["fixed"].get(L)
    if fixed_entry is None:
        def fix(i: int) -> int:
            return L + (-1 - i) if i < 0 else i

        fixed = []
        for action, g, pos, neg, outs, pn, label in entry["candidates"]:
            pos = tuple(sorted(set(map(fix, pos))))
            neg = tuple(sorted(set(map(fix, neg))))
            if set(pos) & set(neg):
                continue
            fixed.append((action, g, pos, neg, outs, pn, label))
        masks = _reach_masks(L, [(c[2], c[3], c[4]) for c in fixed])
        fixed_entry = entry["fixed"][L] = (fixed, masks)
    fixed, masks = fixed_entry
    bits = 0
    for a in state.facts:
        i = index.get(str(a))
        if i is not None:
            bits |= 1 << i
    keep = tuple(_reach(masks, L, bits))
    mkey = (tuple(sorted(index, key=index.get)), keep)
    model = entry["models"].get(mkey)
    if model is None:
        model = _build_model(rules, state.objects, reg, index, fixed, keep)
        if len(entry["models"]) > 64:
            entry["models"].clear()
        entry["models"][mkey] = model
    return model, bits


def _build_model(rules: RuleSet, objects, reg: _Registry, index: dict[str, int], fixed,
                 keep) -> GroundModel:
    L = len(index)
    kept = [c for c, k in zip(fixed, keep, strict=True) if k]
    atoms = tuple(sorted(index, key=index.get))
    actions = sorted({c[0] for c in kept})
    aidx = {a: i for i, a in enumerate(actions)}
    kept.sort(key=lambda c: aidx[c[0]])
    grules = tuple(GroundRule(aidx[c[0]], c[2], c[3], c[4], c[5], c[1], c[6]) for c in kept)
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
