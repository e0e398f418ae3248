"""Relational states: objects, primitive ground facts (closed world) and integer function values.

Derived symbols are never stored; they are computed from the primitive facts
(docs/formats.md, "Relational state"):

    clear(x)     ≡ ¬∃y on(y, x)
    inhandNil()  ≡ ¬∃x inhand(x)
    above(x, y)  ≡ on⁺(x, y), the transitive closure of on
    height(x)    = |{y : above(x, y)}|

A primitive fact not in ``facts`` is false. A comparison such as ``size(a)<2`` holds only when the
function has a value for its arguments (an undefined value satisfies no comparison).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from functools import cached_property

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

DERIVED_PREDICATES = frozenset({"clear", "inhandNil", "above"})
DERIVED_FUNCTIONS = frozenset({"height"})
DERIVED_ARITY = {"clear": 1, "inhandNil": 0, "above": 2, "height": 1}


class FrozenValues(Mapping[Atom, int]):
    """A read-only, hashable mapping from ground function terms to integers."""

    __slots__ = ("_d", "_hash")

    def __init__(self, items: Mapping[Atom, int] | Iterable[tuple[Atom, int]] = ()):
        self._d: dict[Atom, int] = dict(items)
        self._hash: int | None = None

    def __getitem__(self, key: Atom) -> int:
        return self._d[key]

    def __iter__(self) -> Iterator[Atom]:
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

    def __post_init__(self) -> None:
        if not isinstance(self.values, FrozenValues):
            object.__setattr__(self, "values", FrozenValues(self.values))
        if not isinstance(self.facts, frozenset):
            object.__setattr__(self, "facts", frozenset(self.facts))
        if not isinstance(self.objects, tuple):
            object.__setattr__(self, "objects", tuple(self.objects))

    def __hash__(self) -> int:
        return hash((self.objects, self.facts, self.values))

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
        """The state with the positive ground literals added and the negated ones removed."""
        add: set[Atom] = set()
        remove: set[Atom] = set()
        for lit in changes:
            if lit.atom.name in DERIVED_PREDICATES:
                raise ValueError(f"cannot change the derived predicate {lit.atom}")
            (add if lit.positive else remove).add(lit.atom)
        return State(self.objects, (self.facts - remove) | add, self.values)

    # -- JSON ------------------------------------------------------------------------------
    def to_json(self) -> dict:
        return {
            "objects": list(self.objects),
            "facts": sorted(str(a) for a in self.facts),
            "values": dict(sorted((str(k), v) for k, v in self.values.items())),
        }

    @classmethod
    def from_json(cls, obj: object, where: str = "") -> State:
        """Read a state object; errors name ``where`` and the field (``facts[3]``)."""
        pre = f"{where}: " if where else ""
        if not isinstance(obj, dict):
            raise InputError(where, "expected a state object with objects, facts and values")
        unknown = set(obj) - {"objects", "facts", "values"}
        if unknown:
            raise InputError(where, f"unknown field(s) {sorted(unknown)}; a state has objects, "
                                    "facts and values")
        for key in ("objects", "facts"):
            if key not in obj:
                raise InputError(where, f"missing field {key!r}")
        objs = obj["objects"]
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
        facts_raw = obj["facts"]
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
        values_raw = obj.get("values", {})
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
        return cls(tuple(objs), frozenset(facts), FrozenValues(values))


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
