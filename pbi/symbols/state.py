"""Relational states: objects, primitive ground facts (closed world) and integer function values.

Derived symbols are never stored; they are computed from the primitive facts
(docs/formats.md, "Relational state"):

    clear(x)     ≡ ¬∃y on(y, x)
    inhandNil()  ≡ ¬∃x inhand(x)
    above(x, y)  ≡ on⁺(x, y), the transitive closure of on
    height(x)    = |{y : above(x, y)}|

A primitive fact not in ``facts`` is false. A comparison such as ``size(a)<2`` holds only when the
function has a value for its arguments (an undefined value satisfies no comparison).

Beliefs (formats.md, "Beliefs (optional, in a state)"): ``beliefs`` maps ground atoms of
primitive predicates to probabilities strictly between 0 and 1 (independent marginals) and
``presence`` maps objects whose existence is uncertain to their probability. The exact
semantics above (``holds``, the derived symbols) read the facts only; :meth:`State.marginal`
gives an atom's probability: 1 for a fact, its belief otherwise (0 when it has none), at most
the presence of each of its objects (a literal can only hold of an object that exists). A
state without beliefs and presence means what it always meant, and is written without them.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import TypeVar

from pbi.errors import InputError
from pbi.files import read_json, write_text_atomic
from pbi.symbols.literal import (
    TERM_RE,
    Atom,
    Comparison,
    Literal,
    is_variable,
    parse_atom,
    parse_literal,
)

K = TypeVar("K")
V = TypeVar("V")

DERIVED_PREDICATES = frozenset({"clear", "inhandNil", "above"})
DERIVED_FUNCTIONS = frozenset({"height"})
DERIVED_ARITY = {"clear": 1, "inhandNil": 0, "above": 2, "height": 1}


class FrozenValues(Mapping[K, V]):
    """A read-only, hashable mapping (function terms to integers, atoms or objects to
    probabilities)."""

    __slots__ = ("_d", "_hash")

    def __init__(self, items: Mapping[K, V] | Iterable[tuple[K, V]] = ()) -> None:
        self._d: dict[K, V] = dict(items)
        self._hash: int | None = None

    def __getitem__(self, key: K) -> V:
        return self._d[key]

    def __iter__(self) -> Iterator[K]:
        return iter(self._d)

    def __len__(self) -> int:
        return len(self._d)

    def __hash__(self) -> int:
        if self._hash is None:
            self._hash = hash(frozenset(self._d.items()))
        return self._hash

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Mapping):
            return self._d == dict(other.items())
        return NotImplemented

    def __repr__(self) -> str:
        return f"FrozenValues({self._d!r})"


def check_derived_arity(atom: Atom, where: str) -> None:
    """Raise when a derived symbol is used with the wrong number of arguments."""
    n = DERIVED_ARITY.get(atom.name)
    if n is not None and len(atom.args) != n:
        raise InputError(where, f"{atom.name} takes {n} argument(s), got {atom}")


@dataclass(frozen=True)
class State:
    """A relational state. ``facts`` holds primitive ground atoms only, ``values`` ground
    function terms (``size(a)``) with their integer values."""

    objects: tuple[str, ...]
    facts: frozenset[Atom]
    values: Mapping[Atom, int] = field(default_factory=FrozenValues)
    beliefs: Mapping[Atom, float] = field(default_factory=FrozenValues)
    presence: Mapping[str, float] = field(default_factory=FrozenValues)

    def __post_init__(self) -> None:
        for name in ("values", "beliefs", "presence"):
            if not isinstance(getattr(self, name), FrozenValues):
                object.__setattr__(self, name, FrozenValues(getattr(self, name)))
        if any(p >= 1.0 for p in self.presence.values()):  # a certain object just exists
            object.__setattr__(self, "presence", FrozenValues(
                {x: p for x, p in self.presence.items() if p < 1.0}))
        if not isinstance(self.facts, frozenset):
            object.__setattr__(self, "facts", frozenset(self.facts))
        if not isinstance(self.objects, tuple):
            object.__setattr__(self, "objects", tuple(self.objects))

    def __hash__(self) -> int:
        return hash((self.objects, self.facts, self.values, self.beliefs, self.presence))

    # -- beliefs ---------------------------------------------------------------------------
    @property
    def uncertain(self) -> bool:
        """Whether the state carries beliefs or uncertain objects."""
        return bool(self.beliefs) or bool(self.presence)

    def marginal(self, atom: Atom) -> float:
        """P(atom): 1 for a fact, its belief, else 0; at most each argument's presence."""
        p = 1.0 if atom in self.facts else self.beliefs.get(atom, 0.0)
        for x in atom.args:
            p = min(p, self.presence.get(x, 1.0))
        return p

    # -- derived symbols -------------------------------------------------------------------
    @cached_property
    def relations(self) -> dict[str, frozenset[tuple[str, ...]]]:
        """Every predicate (primitive and derived) as the set of argument tuples that hold."""
        rel: dict[str, set[tuple[str, ...]]] = {}
        for a in self.facts:
            rel.setdefault(a.name, set()).add(a.args)
        on = rel.get("on", set())
        covered = {y for (_, y) in ((t[0], t[1]) for t in on if len(t) == 2)}
        rel["clear"] = {(o,) for o in self.objects if o not in covered}
        rel["inhandNil"] = set() if rel.get("inhand") else {()}
        rel["above"] = set(self._above())
        return {k: frozenset(v) for k, v in rel.items()}

    def _above(self) -> set[tuple[str, str]]:
        below: dict[str, set[str]] = {}
        for a in self.facts:
            if a.name == "on" and len(a.args) == 2:
                below.setdefault(a.args[0], set()).add(a.args[1])
        closure: set[tuple[str, str]] = set()
        for x in below:
            seen: set[str] = set()
            stack = list(below[x])
            while stack:
                y = stack.pop()
                if y in seen:
                    continue
                seen.add(y)
                stack.extend(below.get(y, ()))
            closure.update((x, y) for y in seen)
        return closure

    @cached_property
    def all_values(self) -> dict[Atom, int]:
        """Every function value (primitive and ``height``) of the state."""
        vals = dict(self.values)
        counts = {o: 0 for o in self.objects}
        for x, _ in self.relations["above"]:
            counts[x] = counts.get(x, 0) + 1
        for o, n in counts.items():
            vals[Atom("height", (o,))] = n
        return vals

    @cached_property
    def value_table(self) -> dict[tuple[str, tuple[str, ...]], int]:
        """:attr:`all_values` keyed by (function name, arguments)."""
        return {(t.name, t.args): v for t, v in self.all_values.items()}

    def holds(self, lit: Literal | Comparison) -> bool:
        """Whether a ground literal or comparison holds (derived symbols computed)."""
        if isinstance(lit, Comparison):
            v = self.value(lit.term)
            return v is not None and lit.holds_for(v)
        rel = self.relations.get(lit.atom.name)
        truth = rel is not None and lit.atom.args in rel
        return truth if lit.positive else not truth

    def value(self, term: Atom) -> int | None:
        """The value of a ground function term (``size(a)``, ``height(a)``), or None."""
        return self.all_values.get(term)

    def apply(self, changes: Iterable[Literal]) -> State:
        """The state with the positive ground literals added and the negated ones removed
        (an atom changed this way is certain afterwards: its belief is dropped)."""
        add: set[Atom] = set()
        remove: set[Atom] = set()
        for lit in changes:
            if lit.atom.name in DERIVED_PREDICATES:
                raise ValueError(f"cannot change the derived predicate {lit.atom}")
            (add if lit.positive else remove).add(lit.atom)
        beliefs = {a: p for a, p in self.beliefs.items() if a not in add and a not in remove}
        return State(self.objects, (self.facts - remove) | add, self.values, beliefs,
                     self.presence)

    # -- JSON ------------------------------------------------------------------------------
    def to_json(self) -> dict:
        """The state as formats.md writes it (beliefs and presence only when there are)."""
        out: dict = {
            "objects": list(self.objects),
            "facts": sorted(str(a) for a in self.facts),
            "values": dict(sorted((str(k), v) for k, v in self.values.items())),
        }
        if self.beliefs:
            out["beliefs"] = dict(sorted((str(k), p) for k, p in self.beliefs.items()))
        if self.presence:
            out["presence"] = dict(sorted(self.presence.items()))
        return out

    @classmethod
    def from_json(cls, obj: object, where: str = "") -> State:
        """Read a state object; errors name ``where`` and the field (``facts[3]``)."""
        pre = f"{where}: " if where else ""
        if not isinstance(obj, dict):
            raise InputError(where, "expected a state object with objects, facts and values")
        unknown = set(obj) - {"objects", "facts", "values", "beliefs", "presence"}
        if unknown:
            raise InputError(where, f"unknown field(s) {sorted(unknown)}; a state has objects, "
                                    "facts, values and optionally beliefs and presence")
        for key in ("objects", "facts"):
            if key not in obj:
                raise InputError(where, f"missing field {key!r}")
        objs = obj["objects"]
        seen = _read_objects(objs, pre)
        facts = _read_facts(obj["facts"], seen, pre)
        values = _read_values(obj.get("values", {}), seen, pre)
        beliefs = _read_beliefs(obj.get("beliefs", {}), seen, facts, f"{pre}beliefs")
        presence = _read_presence(obj.get("presence", {}), seen, f"{pre}presence")
        return cls(tuple(objs), frozenset(facts), FrozenValues(values), FrozenValues(beliefs),
                   FrozenValues(presence))


def _probability(v: object, where: str, what: str, upper_open: bool) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not 0 < v < 1 and \
            not (v == 1 and not upper_open):
        raise InputError(where, f"expected {what}, got {v!r}")
    return float(v)


def _read_objects(objs: object, pre: str) -> set[str]:
    """The names of a state's ``objects`` (a list of distinct constants)."""
    if not isinstance(objs, list):
        raise InputError(f"{pre}objects", "expected a list of object names")
    seen: set[str] = set()
    for i, o in enumerate(objs):
        if not isinstance(o, str) or not o or is_variable(o) or not _is_constant(o):
            raise InputError(f"{pre}objects[{i}]",
                             f"expected an object name starting with a lower-case letter or "
                             f"digit, got {o!r}")
        if o in seen:
            raise InputError(f"{pre}objects[{i}]", f"object {o!r} is listed twice")
        seen.add(o)
    return seen


def _read_facts(facts_raw: object, seen: set[str], pre: str) -> set[Atom]:
    """A state's ``facts``: positive ground atoms of primitive predicates over ``seen``."""
    if not isinstance(facts_raw, list):
        raise InputError(f"{pre}facts", "expected a list of ground literals")
    facts: set[Atom] = set()
    for i, text in enumerate(facts_raw):
        w = f"{pre}facts[{i}]"
        lit = parse_literal(text, w)
        if isinstance(lit, Comparison) or not lit.positive:
            raise InputError(w, f"expected a positive ground fact such as on(a,b), got {text!r}"
                                " (function values belong in 'values')")
        _check_ground(lit.atom, seen, w)
        if lit.atom.name in DERIVED_PREDICATES or lit.atom.name in DERIVED_FUNCTIONS:
            raise InputError(w, f"{lit.atom.name} is a derived symbol and must not be listed; "
                                "it is computed from the primitive facts")
        facts.add(lit.atom)
    return facts


def _read_values(values_raw: object, seen: set[str], pre: str) -> dict[Atom, int]:
    """A state's ``values``: ground terms of primitive functions over ``seen`` -> integers."""
    if not isinstance(values_raw, dict):
        raise InputError(f"{pre}values", "expected an object mapping terms like size(a) to "
                                         "integers")
    values: dict[Atom, int] = {}
    for key, v in values_raw.items():
        w = f"{pre}values[{key!r}]"
        atom = parse_atom(key, w)
        _check_ground(atom, seen, w)
        if atom.name in DERIVED_FUNCTIONS or atom.name in DERIVED_PREDICATES:
            raise InputError(w, f"{atom.name} is a derived symbol and must not be listed")
        if isinstance(v, bool) or not isinstance(v, int):
            raise InputError(w, f"expected an integer value, got {v!r}")
        values[atom] = v
    return values


def _read_beliefs(raw: object, objects: set[str], facts: set[Atom],
                  where: str) -> dict[Atom, float]:
    if not isinstance(raw, dict):
        raise InputError(where, 'expected an object mapping literals like "on(a,b)" to '
                                "probabilities")
    out: dict[Atom, float] = {}
    for key, p in raw.items():
        w = f"{where}[{key!r}]"
        lit = parse_literal(key, w)
        if isinstance(lit, Comparison) or not lit.positive:
            raise InputError(w, f"expected a positive ground literal such as on(a,b), got "
                                f"{key!r}")
        _check_ground(lit.atom, objects, w)
        if lit.atom.name in DERIVED_PREDICATES or lit.atom.name in DERIVED_FUNCTIONS:
            raise InputError(w, f"{lit.atom.name} is a derived symbol and has no belief; it is "
                                "computed from the primitive marginals")
        if lit.atom in facts:
            raise InputError(w, f"{lit.atom} is also listed in facts (a fact has probability "
                                "1)")
        if lit.atom in out:
            raise InputError(w, f"{lit.atom} is given twice")
        out[lit.atom] = _probability(p, w, "a probability strictly between 0 and 1", True)
    return out


def _read_presence(raw: object, objects: set[str], where: str) -> dict[str, float]:
    if not isinstance(raw, dict):
        raise InputError(where, "expected an object mapping objects to the probability that "
                                "they exist")
    out: dict[str, float] = {}
    for key, p in raw.items():
        w = f"{where}[{key!r}]"
        if key not in objects:
            raise InputError(w, f"{key!r} is not in objects")
        out[key] = _probability(p, w, "a probability in (0, 1]", False)
    return out


def _is_constant(term: str) -> bool:
    return bool(TERM_RE.fullmatch(term)) and not is_variable(term)


def _check_ground(atom: Atom, objects: set[str], where: str) -> None:
    for a in atom.args:
        if is_variable(a):
            raise InputError(where, f"{atom} is not ground: {a} is a variable")
        if a not in objects:
            raise InputError(where, f"{atom} names {a!r}, which is not in objects")


def load_state(path: str | os.PathLike) -> State:
    """Read a state JSON file; errors name the file and field."""
    return State.from_json(read_json(path), str(path))


def write_atomically(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` to ``path`` atomically (see :mod:`pbi.files`)."""
    write_text_atomic(path, text)


def save_state(state: State, path: str | os.PathLike) -> None:
    """Write a state JSON file atomically."""
    write_atomically(path, json.dumps(state.to_json()) + "\n")
