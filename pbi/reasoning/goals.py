"""Goals (shared/formats.md, "Goals"), exactly on relational states and as rewards for planning.

Two kinds:

- ``{"literals": [...]}``: a conjunction of ground literals g_1 … g_n;
- ``{"builtin": "clearance"}``: for every colour c, the objects O_c with ``colour(x) = c`` stand
  in a single pile on a table in which every object but the bottom one is on an object of
  colour c (so no other object is on a member of O_c, and at most one on each), and nothing is
  in hand.

Rewards (used per time step by every planner; the same function on exact states and beliefs):

- literal goals: R = ½ Π_i m_i + ½ (1/n) Σ_i C_i, where m_i is the marginal of g_i (1 or 0 on
  an exact state; under a factored belief the literal marginals, derived literals by the belief's
  approximation). The product is the goal's probability under the factorisation; the mean is a
  shaping term that rewards progress towards each literal: C_i = V_i · C_j, with V_i the relaxed
  regression value of g_i (:mod:`pbi.reasoning.regression`: 1 when it holds, κ^k roughly when
  achieving it takes k more actions) and, for a goal literal on(a,b) whose b must itself stand
  on something by another goal literal g_j = on(b,c), the factor C_j (so a tower is credited
  from the bottom up; C_j = 1 otherwise). R ≤ 1, and R = 1 exactly when every literal holds
  (V_i < 1 whenever m_i < 1).
- clearance: a shaping that credits each coloured object by its position in a correctly built
  pile of its colour:

      good(x)  = on(x,t) for a table t,  or  on(x,y) ∧ colour(y) = colour(x) ∧ good(y)
      depth(x) = 1 on a table,  depth(y) + 1 on a good y of its colour   (when good(x))
      score(s) = Σ_x [good(x)·depth(x) + (1 − δ)·inhand(x)]
                 − Σ_x Σ_{y of another colour or uncoloured} on(x,y),
      R = score / max,   max = Σ_c |O_c| (|O_c| + 1) / 2,   δ = 0.1.

  An object on a wrongly built pile of its colour scores 0, one in hand 1 − δ (a little less
  than on the table, so that picking up an object costs little), one on a foreign object −1 (it
  blocks that object). The good objects of colour c form piles of sizes k_1, k_2, … and h of them
  are in hand, with Σ k_i + h ≤ |O_c|, scoring Σ k_i (k_i + 1)/2 + (1 − δ) h ≤ |O_c|(|O_c| + 1)/2,
  with equality exactly for a single pile holding all of O_c (h ≥ 1 loses at least h·δ). In a
  physical blocks-world state (each object on at most one object, no cycles, at most one object
  on a non-table object) R = 1 therefore exactly when the goal holds, R < 1 otherwise. The
  superlinear credit makes merging piles pay: moving the top object of a good pile of size a
  onto one of size b ≥ a gains 1 + b − a. Under a factored belief the indicators get marginals
  by the recursions

      G(x) = Σ_t b(on(x,t)) + Σ_{y same colour} b(on(x,y)) G(y),
      E(x) = Σ_t b(on(x,t)) + Σ_{y same colour} b(on(x,y)) (E(y) + G(y))      (E ≈ E[good·depth])

  (the ``on`` atoms of x are mutually exclusive; independence is assumed along the pile;
  iterated |objects| times), and R = (Σ_x E(x) + (1 − δ) Σ_x b(inhand(x)) − Σ cross b(on(x,y)))
  / max.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pbi.errors import InputError
from pbi.files import read_json
from pbi.reasoning.ground import GroundModel
from pbi.reasoning.regression import Regression
from pbi.symbols.literal import Atom, Comparison, Literal, parse_literal
from pbi.symbols.state import State

BUILTINS = ("clearance",)
HOLD_DISCOUNT = 0.1


@dataclass(frozen=True)
class Goal:
    """A goal as written in a goal file: ground ``literals`` or a ``builtin`` name."""

    literals: tuple[Literal | Comparison, ...] = ()
    builtin: str | None = None

    def satisfied(self, state: State) -> bool:
        """Whether the goal holds exactly in ``state``."""
        if self.builtin == "clearance":
            return clearance_holds(state)
        return all(state.holds(lit) for lit in self.literals)

    def to_json(self) -> dict:
        """The goal as written in a goal file."""
        if self.builtin is not None:
            return {"builtin": self.builtin}
        return {"literals": [str(x) for x in self.literals]}

    def __str__(self) -> str:
        return self.builtin if self.builtin else " ∧ ".join(str(x) for x in self.literals)


def goal_from_json(obj: object, where: str = "") -> Goal:
    """Read a goal object; errors name ``where`` and the field."""
    pre = f"{where}: " if where else ""
    if not isinstance(obj, dict):
        raise InputError(where, 'expected a goal object {"literals": [...]} or '
                         '{"builtin": "clearance"}')
    keys = set(obj)
    if keys == {"builtin"}:
        name = obj["builtin"]
        if name not in BUILTINS:
            raise InputError(f"{pre}builtin", f"unknown builtin goal {name!r}; expected one of "
                             + ", ".join(BUILTINS))
        return Goal(builtin=name)
    if keys == {"literals"}:
        lits = obj["literals"]
        if not isinstance(lits, list):
            raise InputError(f"{pre}literals", "expected a list of ground literals")
        out = []
        for i, text in enumerate(lits):
            w = f"{pre}literals[{i}]"
            lit = parse_literal(text, w)
            atom = lit.term if isinstance(lit, Comparison) else lit.atom
            if not atom.is_ground():
                raise InputError(w, f"expected a ground literal, got {text!r}")
            out.append(lit)
        return Goal(literals=tuple(out))
    raise InputError(where, f"expected exactly one field, 'literals' or 'builtin'; got "
                     f"{sorted(keys)}")


def load_goal(path: str | Path) -> Goal:
    """Read a goal file; errors name the file and field."""
    return goal_from_json(read_json(path), str(path))


def _colours(state: State) -> dict[str, int]:
    return {a.args[0]: v for a, v in state.values.items()
            if a.name == "colour" and len(a.args) == 1 and a.args[0] in state.objects}


def clearance_holds(state: State) -> bool:
    """The clearance goal on an exact state (see the module docstring)."""
    if any(a.name == "inhand" for a in state.facts):
        return False
    colour = _colours(state)
    tables = {a.args[0] for a in state.facts if a.name == "table" and len(a.args) == 1}
    below: dict[str, list[str]] = {}
    above: dict[str, list[str]] = {}
    for a in state.facts:
        if a.name == "on" and len(a.args) == 2:
            below.setdefault(a.args[0], []).append(a.args[1])
            above.setdefault(a.args[1], []).append(a.args[0])
    groups: dict[int, list[str]] = {}
    for x, c in colour.items():
        groups.setdefault(c, []).append(x)
    return piles_sorted(groups.items(), colour, below, above, tables)


def piles_sorted(groups: Iterable[tuple[int, Sequence]], colour_of: Mapping, below: Mapping,
                 above: Mapping, tables: set) -> bool:
    """Every colour group stands in one pile: each member rests on exactly one thing, either a
    member of its own colour or (exactly one member per group) a table, and carries at most one
    object, of its own colour. ``groups``: (colour, members) pairs; ``below``/``above``: what
    each object stands on / carries."""
    for c, members in groups:
        bottoms = 0
        for x in members:
            under = below.get(x, [])
            if len(under) != 1:
                return False
            y = under[0]
            if colour_of.get(y) == c:
                pass
            elif y in tables:
                bottoms += 1
            else:
                return False
            on_top = above.get(x, [])
            if len(on_top) > 1 or any(colour_of.get(z) != c for z in on_top):
                return False
        if bottoms != 1:
            return False
    return True


@dataclass(frozen=True)
class GroundGoal:
    """A goal compiled against a :class:`~pbi.reasoning.ground.GroundModel`.

    ``kind`` "literals": ``pos``/``neg`` index the model's literal space, ``impossible`` marks a
    static literal that fails. ``kind`` "clearance": ``on_idx`` (n, n) atom index of on(x,y) (or
    the FALSE column), ``same``/``cross`` (n, n) 0/1 masks, ``table_of`` (n, n) 1 where y is a
    table and x coloured, and ``max_score`` give the shaping; ``groups`` (object indices per
    colour), ``tables`` and ``inhand`` (atom indices) decide it exactly. ``kind`` "any": one of
    the literal goals in ``parts`` (disjoint cubes) holds; its reward is the best part's.
    """

    kind: str
    pos: tuple[int, ...] = ()
    neg: tuple[int, ...] = ()
    impossible: bool = False
    on_idx: np.ndarray | None = None
    same: np.ndarray | None = None
    cross: np.ndarray | None = None
    table_of: np.ndarray | None = None
    max_score: float = 1.0
    groups: tuple[tuple[int, ...], ...] = ()
    tables: tuple[int, ...] = ()
    inhand: tuple[int, ...] = ()
    held: tuple[int, ...] = ()
    regression: Regression | None = None
    vidx: tuple[int, ...] = ()
    chain: tuple[int, ...] = ()
    parts: tuple[GroundGoal, ...] = ()

    def satisfied(self, model: GroundModel, bits: int) -> bool:
        """Whether the goal holds exactly in the state ``bits`` of ``model``."""
        if self.kind == "any":
            return any(p.satisfied(model, bits) for p in self.parts)
        if self.kind == "literals":
            if self.impossible:
                return False
            return all(model.literal_holds(bits, i) for i in self.pos) and not any(
                model.literal_holds(bits, i) for i in self.neg)
        if any(bits >> i & 1 for i in self.inhand):
            return False
        colour_of = {x: c for c, g in enumerate(self.groups) for x in g}
        below: dict[int, list[int]] = {}
        above: dict[int, list[int]] = {}
        for a, x, y in zip(model.on.atom, model.on.upper, model.on.lower, strict=True):
            if bits >> a & 1:
                below.setdefault(x, []).append(y)
                above.setdefault(y, []).append(x)
        return piles_sorted(enumerate(self.groups), colour_of, below, above, set(self.tables))

    def atoms(self, model: GroundModel) -> set[int]:
        """The primitive atoms a literal goal (or a disjunction of them) tests."""
        parts = self.parts if self.kind == "any" else (self,)
        return {i for p in parts for i in p.pos + p.neg if i < model.n_atoms}

    def reward_bits(self, model: GroundModel, bits: int) -> float:
        """The reward R of an exact state."""
        if self.kind == "literals" and self.impossible:
            return 0.0
        ext = np.zeros((1, model.n_literals + 2))
        ext[0, : model.n_atoms] = [(bits >> i) & 1 for i in range(model.n_atoms)]
        for d in range(len(model.derived)):
            ext[0, model.n_atoms + d] = float(model.derived_holds(bits, d))
        ext[0, model.n_literals] = 1.0
        return float(self.reward_belief(ext)[0])

    def literal_marginals(self, ext: np.ndarray) -> np.ndarray:
        """The marginal of each goal literal (N, n) under beliefs ``ext`` (literal goals; the
        literals of every part of an "any" goal, in order)."""
        parts = self.parts if self.kind == "any" else (self,)
        cols = [ext[:, list(p.pos)] for p in parts] + [1.0 - ext[:, list(p.neg)] for p in parts]
        return np.concatenate(cols, axis=1) if cols else np.zeros((ext.shape[0], 0))

    def literal_names(self, model: GroundModel) -> list[str]:
        """The texts of the literals of :meth:`literal_marginals`, in its order."""
        parts = self.parts if self.kind == "any" else (self,)
        return [model.literal_name(i) for p in parts for i in p.pos] + \
            ["-" + model.literal_name(i) for p in parts for i in p.neg]

    def probability(self, ext: np.ndarray) -> np.ndarray:
        """The goal's probability (N,) under factored beliefs: the product of the literal
        marginals (summed over the disjoint parts of an "any" goal); the reward for the
        clearance goal, which is 1 exactly when it holds."""
        if self.kind == "clearance":
            return self.reward_belief(ext)
        if self.kind == "any":
            return np.sum([p.probability(ext) for p in self.parts], axis=0)
        if self.impossible:
            return np.zeros(ext.shape[0])
        return self.literal_marginals(ext).prod(axis=1)

    def reward_belief(self, ext: np.ndarray) -> np.ndarray:
        """Reward of each belief row; ``ext`` (N, K) holds literal marginals (see prada)."""
        if self.kind == "any":
            return np.max([p.reward_belief(ext) for p in self.parts], axis=0)
        if self.kind == "literals":
            if self.impossible:
                return np.zeros(ext.shape[0])
            m = np.concatenate([ext[:, list(self.pos)], 1.0 - ext[:, list(self.neg)]], axis=1)
            if m.shape[1] == 0:
                return np.ones(ext.shape[0])
            if self.regression is None:
                shaped = m
            else:
                v = self.regression.values(ext)[:, list(self.vidx)]
                shaped = v.copy()
                for _ in range(len(self.chain)):
                    below = np.concatenate([shaped, np.ones((ext.shape[0], 1))], axis=1)
                    shaped = v * below[:, list(self.chain)]
            return 0.5 * m.prod(axis=1) + 0.5 * shaped.mean(axis=1)
        on = ext[:, self.on_idx]  # (N, n, n)
        n = on.shape[1]
        on_table = (on * self.table_of).sum(axis=2)  # (N, n)
        stack = on * self.same
        good = on_table.copy()
        depth = on_table.copy()
        for _ in range(n):
            depth = on_table + np.einsum("nxy,ny->nx", stack, depth + good)
            good = on_table + np.einsum("nxy,ny->nx", stack, good)
        score = depth.sum(axis=1) - (on * self.cross).sum(axis=(1, 2))
        if self.held:
            score = score + (1.0 - HOLD_DISCOUNT) * ext[:, list(self.held)].sum(axis=1)
        return score / self.max_score


def clearance_distance(goal: GroundGoal, model: GroundModel, bits: int) -> float:
    """A distance estimate to the clearance goal in an exact state: every coloured object that
    is not in the tallest correctly built pile of its colour must be grabbed and put down (2
    actions; 1 if it is in hand already). 0 exactly at the goal in a physical blocks-world
    state."""
    colour_of = {x: c for c, g in enumerate(goal.groups) for x in g}
    below: dict[int, int] = {}
    for a, x, y in zip(model.on.atom, model.on.upper, model.on.lower, strict=True):
        if bits >> a & 1:
            below[x] = y
    tables = set(goal.tables)
    depth: dict[int, int] = {}

    def good_depth(x: int, seen: frozenset[int] = frozenset()) -> int:
        if x in depth:
            return depth[x]
        y = below.get(x)
        if y is None or x in seen:
            d = 0
        elif y in tables:
            d = 1
        elif colour_of.get(y) == colour_of.get(x):
            d = good_depth(y, seen | {x})
            d = d + 1 if d else 0
        else:
            d = 0
        depth[x] = d
        return d

    held = {i for i in goal.held if bits >> i & 1}
    n_held = len(held)
    total = 0.0
    for members in goal.groups:
        tallest = max((good_depth(x) for x in members), default=0)
        total += 2 * (len(members) - tallest)
    return total - n_held


def compile_goal(goal: Goal, model: GroundModel, state: State) -> GroundGoal:
    """Compile ``goal`` for ``model`` (grounded with :func:`goal_literals` registered)."""
    if goal.builtin == "clearance":
        return _clearance_goal(model, state)
    pos: list[int] = []
    neg: list[int] = []
    impossible = False
    for lit in goal.literals:
        positive = lit.positive if isinstance(lit, Literal) else True
        name = str(lit.atom) if isinstance(lit, Literal) else str(lit)
        i = model.literal_index(name)
        if i is None:
            if not state.holds(lit):
                impossible = True
            continue
        (pos if positive else neg).append(i)
    return literal_goal(model, pos, neg, impossible)


def _clearance_goal(model: GroundModel, state: State) -> GroundGoal:
    """The clearance goal's tables for ``model``, the colours read from ``state``: the on
    literals within a colour, across colours and onto a table, the inhand literals (of a
    coloured object: ``held``), the colour groups and the best score."""
    colour = _colours(state)
    obj = {o: i for i, o in enumerate(model.objects)}
    tables = sorted(obj[a.args[0]] for a in state.facts
                    if a.name == "table" and len(a.args) == 1 and a.args[0] in obj)
    n = len(model.objects)
    false = model.n_literals + 1  # the FALSE column of the extended marginals
    on_idx = np.full((n, n), false, dtype=np.int64)
    same = np.zeros((n, n))
    cross = np.zeros((n, n))
    table_of = np.zeros((n, n))
    for x in model.objects:
        for y in model.objects:
            i = model.atom_index(str(Atom("on", (x, y))))
            if i is None:
                continue
            on_idx[obj[x], obj[y]] = i
            if x in colour:
                if y in colour and colour[y] == colour[x]:
                    same[obj[x], obj[y]] = 1.0
                elif obj[y] in tables:
                    table_of[obj[x], obj[y]] = 1.0
                else:
                    cross[obj[x], obj[y]] = 1.0
            elif y in colour and obj[x] not in tables:
                cross[obj[x], obj[y]] = 1.0
    inhand = []
    held = []
    for x in model.objects:
        i = model.atom_index(str(Atom("inhand", (x,))))
        if i is not None:
            inhand.append(i)
            if x in colour:
                held.append(i)
    groups: dict[int, list[int]] = {}
    for x, c in sorted(colour.items()):
        groups.setdefault(c, []).append(obj[x])
    max_score = sum(len(g) * (len(g) + 1) / 2 for g in groups.values()) or 1.0
    return GroundGoal("clearance", on_idx=on_idx, same=same, cross=cross, table_of=table_of,
                      max_score=max_score,
                      groups=tuple(tuple(g) for g in groups.values()),
                      tables=tuple(tables), inhand=tuple(inhand), held=tuple(held))


def literal_goal(model: GroundModel, pos: Sequence[int], neg: Sequence[int],
                 impossible: bool = False) -> GroundGoal:
    """A conjunction of model literals (indices), with its regression shaping."""
    K, L = model.n_literals + 2, model.n_atoms
    vidx = tuple(pos) + tuple(K + i if i < L else K + L + (i - L) for i in neg)
    reg = Regression(model, vidx)
    below_of: dict[str, int] = {}
    onto: list[tuple[str, str] | None] = []
    for k, i in enumerate(pos):
        name = model.literal_name(i)
        if name.startswith("on(") and name.count(",") == 1:
            x, y = name[3:-1].split(",")
            below_of[x] = k
            onto.append((x, y))
        else:
            onto.append(None)
    n = len(vidx)
    chain = []
    for k in range(n):
        pair = onto[k] if k < len(onto) else None
        j = below_of.get(pair[1], n) if pair else n
        chain.append(j if j != k else n)
    return GroundGoal("literals", tuple(pos), tuple(neg), impossible, regression=reg,
                      vidx=vidx, chain=tuple(chain))


def cube_goal(model: GroundModel,
              cubes: Sequence[tuple[Sequence[int], Sequence[int]]]) -> GroundGoal:
    """A disjunction of disjoint cubes of model literals (no cube: a goal that never holds);
    its reward is the best of its cubes' (1 exactly when one holds)."""
    if not cubes:
        return literal_goal(model, (), (), impossible=True)
    if len(cubes) == 1:
        return literal_goal(model, *cubes[0])
    return GroundGoal("any", parts=tuple(literal_goal(model, p, n) for p, n in cubes))


def goal_literals(goal: Goal, state: State) -> list[Literal | Comparison]:
    """Ground literals the model must register for :func:`compile_goal`."""
    if goal.builtin == "clearance":
        out: list[Literal | Comparison] = []
        for x in state.objects:
            out.append(Literal(Atom("inhand", (x,))))
            for y in state.objects:
                if x != y:
                    out.append(Literal(Atom("on", (x, y))))
        return out
    return list(goal.literals)
