"""Literals of the relational language: atoms, (negated) literals and function comparisons.

Syntax (docs/formats.md, "Literals"): ``name(arg, ...)``, a predicate of arity 0 is
``name()``; white space between tokens is ignored. An argument starting with an upper-case letter
is a variable (``X``, ``Y2``), one starting with a lower-case letter or a digit is an object
constant (``a``, ``b3``, ``t``). A leading ``-`` negates a literal. A function term compared with
an integer is a :class:`Comparison`: ``size(X)<2``, ``size(a)=2``, with ``op`` one of
``= != < <= > >=``.

The text form written by ``str`` has no white space, so ``parse_literal(str(x)) == x``.
"""

from __future__ import annotations

import operator
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from pbi.errors import InputError

COMPARISON_OPS: dict[str, Callable[[int, int], bool]] = {
    "=": operator.eq,
    "!=": operator.ne,
    "<": operator.lt,
    "<=": operator.le,
    ">": operator.gt,
    ">=": operator.ge,
}

_NAME = r"[A-Za-z_][A-Za-z0-9_]*"
TERM_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_]*")
_LITERAL_RE = re.compile(
    r"\s*(?P<neg>-)?\s*(?P<name>" + _NAME + r")\s*\((?P<args>[^()]*)\)\s*"
    r"(?:(?P<op>!=|<=|>=|=|<|>)\s*(?P<value>[+-]?\s*[0-9]+)\s*)?"
)
_EXPECTED = "expected a literal such as on(a,b), -on(X,Y), inhandNil() or size(X)<2"


def is_variable(term: str) -> bool:
    """A term is a variable when its first letter is upper-case (``X``, ``Y2``)."""
    return term[:1].isupper()


@dataclass(frozen=True)
class Atom:
    """A predicate or function symbol applied to terms: ``on(a,b)``, ``size(X)``, ``grab(a)``."""

    name: str
    args: tuple[str, ...] = ()

    def __hash__(self) -> int:
        # atoms are hashed very often (states are sets of atoms); the hash is cached, and left
        # out of pickles because string hashes differ between processes
        h = self.__dict__.get("_hash")
        if h is None:
            h = hash((self.name, self.args))
            object.__setattr__(self, "_hash", h)
        return h

    def __getstate__(self) -> dict:
        return {"name": self.name, "args": self.args}

    def substitute(self, binding: Mapping[str, str]) -> Atom:
        """The atom with every variable found in ``binding`` replaced by its object."""
        return Atom(self.name, tuple(binding.get(a, a) for a in self.args))

    def variables(self) -> tuple[str, ...]:
        """The variables among the arguments, in order, without repetition."""
        return tuple(dict.fromkeys(a for a in self.args if is_variable(a)))

    def is_ground(self) -> bool:
        return not any(is_variable(a) for a in self.args)

    def __str__(self) -> str:
        return f"{self.name}({','.join(self.args)})"


@dataclass(frozen=True)
class Literal:
    """An atom or its negation (``positive=False``, written ``-on(X,Y)``)."""

    atom: Atom
    positive: bool = True

    def substitute(self, binding: Mapping[str, str]) -> Literal:
        return Literal(self.atom.substitute(binding), self.positive)

    def negated(self) -> Literal:
        return Literal(self.atom, not self.positive)

    def variables(self) -> tuple[str, ...]:
        return self.atom.variables()

    def __str__(self) -> str:
        return str(self.atom) if self.positive else f"-{self.atom}"


@dataclass(frozen=True)
class Comparison:
    """A function term compared with an integer: ``size(X)<2`` holds for ``v`` when ``v < 2``."""

    term: Atom
    op: str
    value: int

    def __post_init__(self) -> None:
        if self.op not in COMPARISON_OPS:
            raise ValueError(f"comparison operator must be one of {' '.join(COMPARISON_OPS)}")

    def substitute(self, binding: Mapping[str, str]) -> Comparison:
        return Comparison(self.term.substitute(binding), self.op, self.value)

    def holds_for(self, v: int) -> bool:
        """Whether the function value ``v`` satisfies ``v op value``."""
        return bool(COMPARISON_OPS[self.op](v, self.value))

    def variables(self) -> tuple[str, ...]:
        return self.term.variables()

    def __str__(self) -> str:
        return f"{self.term}{self.op}{self.value}"


def _parse(text: object, where: str) -> tuple[bool, Atom, str | None, int | None]:
    if not isinstance(text, str):
        raise InputError(where, f"{_EXPECTED}, got {type(text).__name__} {text!r}")
    m = _LITERAL_RE.fullmatch(text)
    if m is None:
        raise InputError(where, f"{_EXPECTED}, got {text!r}")
    raw_args = m.group("args").strip()
    args: tuple[str, ...] = ()
    if raw_args:
        args = tuple(a.strip() for a in raw_args.split(","))
        for a in args:
            if not TERM_RE.fullmatch(a):
                raise InputError(
                    where,
                    f"argument {a!r} of {text!r} is not a term (a variable such as X or an object "
                    "such as a, b3)",
                )
    value = m.group("value")
    return (
        m.group("neg") is None,
        Atom(m.group("name"), args),
        m.group("op"),
        None if value is None else int(value.replace(" ", "")),
    )


def parse_literal(text: object, where: str = "") -> Literal | Comparison:
    """Parse ``on(a,b)``, ``-on(X,Y)`` or ``size(X)<2``; errors name ``where``."""
    positive, atom, op, value = _parse(text, where)
    if op is None:
        return Literal(atom, positive)
    if not positive:
        raise InputError(
            where, f"a comparison cannot be negated; write the opposite operator in {text!r}"
        )
    assert value is not None
    return Comparison(atom, op, value)


def parse_atom(text: object, where: str = "") -> Atom:
    """Parse a positive atom without comparison, such as an action ``grab(a)``."""
    positive, atom, op, _ = _parse(text, where)
    if not positive or op is not None:
        raise InputError(where, f"expected an atom such as grab(a) (no '-', no comparison), "
                                f"got {text!r}")
    return atom
