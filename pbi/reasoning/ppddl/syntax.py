"""The typed syntax of PPDDL domains and problems, as the reader builds it.

Terms are strings: a variable starts with ``?``, anything else is an object or constant name.
Every node keeps the line it was read on (``line``), so that the grounder can name the file and
line of what it rejects.

Conditions (preconditions, goals, ``when`` conditions) are :data:`Formula` trees: atoms,
equalities, ``not``, ``and``, ``or``, ``imply``, ``exists`` and ``forall``. Effects are
:data:`Effect` trees: literals, ``and``, ``probabilistic`` (branches with exact rational
probabilities; the remainder is "no effect"), ``when``, ``forall`` and reward changes
(``increase``/``decrease`` of ``reward``; an increase of ``total-cost`` is a decrease of the
reward).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction

Typed = tuple[tuple[str, tuple[str, ...]], ...]  # (name, types: one, or several for 'either')


@dataclass(frozen=True)
class Atom:
    pred: str
    args: tuple[str, ...]
    line: int = 0

    def ground(self, binding: dict[str, str]) -> tuple[str, ...]:
        """(pred, args…) with the variables of ``binding`` replaced."""
        return (self.pred,) + tuple(binding.get(t, t) for t in self.args)


@dataclass(frozen=True)
class Equal:
    left: str
    right: str
    line: int = 0


@dataclass(frozen=True)
class Not:
    body: Formula
    line: int = 0


@dataclass(frozen=True)
class And:
    items: tuple[Formula, ...]
    line: int = 0


@dataclass(frozen=True)
class Or:
    items: tuple[Formula, ...]
    line: int = 0


@dataclass(frozen=True)
class Imply:
    condition: Formula
    consequence: Formula
    line: int = 0


@dataclass(frozen=True)
class Quantified:
    """``exists`` (``universal`` False) or ``forall`` over typed variables."""

    universal: bool
    variables: Typed
    body: Formula
    line: int = 0


Formula = Atom | Equal | Not | And | Or | Imply | Quantified


@dataclass(frozen=True)
class Literal:
    atom: Atom
    positive: bool
    line: int = 0


@dataclass(frozen=True)
class EffectAnd:
    items: tuple[Effect, ...]
    line: int = 0


@dataclass(frozen=True)
class Probabilistic:
    branches: tuple[tuple[Fraction, Effect], ...]
    line: int = 0


@dataclass(frozen=True)
class When:
    condition: Formula
    effect: Effect
    line: int = 0


@dataclass(frozen=True)
class ForallEffect:
    variables: Typed
    effect: Effect
    line: int = 0


@dataclass(frozen=True)
class Reward:
    """A change of the reward by ``amount`` (negative for a decrease or a cost)."""

    amount: Fraction
    line: int = 0


Effect = Literal | EffectAnd | Probabilistic | When | ForallEffect | Reward


@dataclass(frozen=True)
class Action:
    name: str
    parameters: Typed
    precondition: Formula
    effect: Effect
    line: int


@dataclass
class Domain:
    name: str
    path: str
    line: int = 0
    requirements: tuple[str, ...] = ()
    types: dict[str, tuple[str, ...]] = field(default_factory=dict)  # type -> parent types
    constants: dict[str, tuple[str, ...]] = field(default_factory=dict)
    predicates: dict[str, int] = field(default_factory=dict)
    functions: tuple[str, ...] = ()
    actions: list[Action] = field(default_factory=list)


@dataclass
class Problem:
    name: str
    path: str
    domain: str
    line: int = 0
    objects: dict[str, tuple[str, ...]] = field(default_factory=dict)
    init: set[tuple[str, ...]] = field(default_factory=set)
    goal: Formula = field(default_factory=lambda: And(()))
    goal_reward: Fraction | None = None
    metric: str | None = None  # "maximize reward" / "minimize total-cost"
