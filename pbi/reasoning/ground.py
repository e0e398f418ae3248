"""The ground planning model: ground rules over a fixed set of objects, indexed by action.

Every planner in :mod:`pbi.reasoning` (PRADA, A-PRADA, UCT, SST, value iteration) works on a
:class:`GroundModel`, whatever it was built from: NID rules grounded over a relational state
or a PPDDL domain and problem.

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

Models are built by :func:`pbi.reasoning.grounding.ground_rules` (NID rules over a relational
state: static literals decided, unreachable rules pruned) and by
:func:`pbi.reasoning.ppddl.ground_problem` (a PPDDL domain and problem). Ground rules that no
state reachable from the initial one can satisfy are found by :func:`relaxed_reachable_rules`.

For planning the noise outcome is modelled as *no change*; the symbolic simulator uses its own
noise model for the world (see :mod:`pbi.reasoning.simulator`), and PRADA spreads a small mass
over the changeable literals (see :mod:`pbi.reasoning.prada`).

``exclusive`` marks models whose ground rules of one action have mutually exclusive contexts
by construction (PPDDL actions split by the conditions of their ``when`` effects); PRADA then
uses P(r applies) = φ_r instead of φ_r·Π_{r'≠r}(1 − φ_r').
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Collection, Iterable, Sequence
from dataclasses import dataclass, field, replace
from typing import Generic, TypeVar

import numpy as np

T = TypeVar("T")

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
    """One outcome of a ground rule: probability p, the atoms it adds and deletes, and the
    reward it earns (PPDDL's reward effects; 0 for NID rules)."""

    p: float
    add: tuple[int, ...]
    delete: tuple[int, ...]
    reward: float = 0.0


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
    # derived in __post_init__ (not arguments, not compared, not shown)
    _index: dict[str, int] = field(init=False, repr=False, compare=False)
    _by_action: tuple[tuple[int, ...], ...] = field(init=False, repr=False, compare=False)
    _masks: tuple[_RuleMasks, ...] = field(init=False, repr=False, compare=False)
    _none_masks: tuple[int, ...] = field(init=False, repr=False, compare=False)
    _action_index: dict[str, int] = field(init=False, repr=False, compare=False)
    _outcome_memo: dict = field(init=False, repr=False, compare=False)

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
        # the memo of :meth:`outcomes`, the model's own (a model is immutable)
        object.__setattr__(self, "_outcome_memo", {})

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

    def without(self, actions: Collection[str]) -> GroundModel:
        """The model in which the actions ``actions`` names have no rule, so no planner takes
        them (the same atoms and actions; this model when none of them is one of its
        actions)."""
        names = set(actions)
        out = {i for i, a in enumerate(self.actions) if a in names}
        if not out:
            return self
        return replace(self, rules=tuple(r for r in self.rules if r.action not in out))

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
        cache = self._outcome_memo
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

    def reward(self, bits: int, action: int, nxt: int) -> float:
        """E[reward | s, a, s'] of the outcomes of the rule covering ``action`` in ``bits``
        that lead to ``nxt`` (0 when none does, or for the noise outcome)."""
        r = self.covering(bits, action)
        if r is None:
            return 0.0
        total = weight = 0.0
        for k, o in enumerate(self.rules[r].outcomes):
            if self.successor(bits, r, k) == nxt:
                total += o.p * o.reward
                weight += o.p
        return total / weight if weight > 0 else 0.0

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


RuleSketch = tuple[Sequence[int], Sequence[int], Sequence[GroundOutcome]]  # pos, neg, outcomes


def relaxed_reachable_rules(
    n_atoms: int,
    rules: Sequence[RuleSketch],
    initial: int,
) -> list[bool]:
    """Which rules may ever hold, by a relaxed (delete-free, both-polarities) reachability.

    Starting from the atoms true (R⁺) and false (R⁻) in the initial state, a rule may hold when
    its primitive ``pos`` ⊆ R⁺ and ``neg`` ⊆ R⁻ (derived literals are assumed possible); its
    outcomes then add their add sets to R⁺ and delete sets to R⁻. Iterated to the fixpoint. A
    rule never marked can hold in no state reachable from ``initial``, so it may be pruned.
    """
    return reach_from_masks(rule_reach_masks(n_atoms, rules), n_atoms, initial)


def rule_reach_masks(n_atoms: int,
                     rules: Sequence[RuleSketch]) -> list[tuple[int, int, int, int]]:
    """Per rule the bit masks (pos, neg, ever added, ever deleted) of its primitive atoms."""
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


def reach_from_masks(masks: Sequence[tuple[int, int, int, int]], n_atoms: int,
                     initial: int, maybe: int = 0) -> list[bool]:
    """The fixpoint of :func:`relaxed_reachable_rules` from precomputed masks; the atoms of
    ``maybe`` (uncertain ones) may start true or false."""
    full = (1 << n_atoms) - 1
    can_true = initial | maybe
    can_false = (full & ~initial) | maybe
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




class ModelCache(Generic[T]):
    """Values computed once per ground model (compiled arrays, tables), owned by whoever
    computes them. Keyed by the model's identity: a model is immutable, and the cache holds
    the model it was computed for, so an identity is never reused while cached. At most
    ``size`` models are kept (least recently used first out)."""

    def __init__(self, build: Callable[[GroundModel], T], size: int = 16) -> None:
        self._build = build
        self._size = size
        self._items: OrderedDict[int, tuple[GroundModel, T]] = OrderedDict()

    def get(self, model: GroundModel) -> T:
        """The value for ``model``, built on first use."""
        key = id(model)
        hit = self._items.get(key)
        if hit is not None and hit[0] is model:
            self._items.move_to_end(key)
            return hit[1]
        value = self._build(model)
        self._items[key] = (model, value)
        while len(self._items) > self._size:
            self._items.popitem(last=False)
        return value
