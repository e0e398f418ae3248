"""Conditions, effects, typed lists and numbers of PPDDL, read from s-expressions into the
typed syntax (:mod:`pbi.reasoning.ppddl.syntax`) and checked against the domain's predicates;
used by :mod:`pbi.reasoning.ppddl.reader`. Errors name the file and line.
"""

from __future__ import annotations

from fractions import Fraction

from pbi.errors import InputError
from pbi.reasoning.ppddl.sexpr import SList, Sym, line_of
from pbi.reasoning.ppddl.syntax import (
    And,
    Atom,
    Domain,
    Effect,
    EffectAnd,
    Equal,
    ForallEffect,
    Formula,
    Imply,
    Literal,
    Not,
    Or,
    Probabilistic,
    Quantified,
    Reward,
    Typed,
    When,
)

REWARD_FUNCTIONS = ("reward", "total-cost")
CONNECTIVES = ("and", "or", "not", "imply", "exists", "forall", "when", "probabilistic",
               "increase", "decrease", "oneof")


class Where:
    """The file being read, for error locations."""

    def __init__(self, name: str) -> None:
        self.name = name

    def at(self, x: object, default: int = 0) -> str:
        return f"{self.name}:{line_of(x, default)}"

    def error(self, x: object, message: str, default: int = 0) -> InputError:
        return InputError(self.at(x, default), message)


def expect_list(w: Where, x: object, what: str, default: int = 0) -> SList:
    if not isinstance(x, SList):
        raise w.error(x, f"expected {what}, found {x!r}", default)
    return x


def name_of(w: Where, x: object, what: str, default: int = 0) -> str:
    if not isinstance(x, Sym):
        raise w.error(x, f"expected {what}, found a list", default)
    return str(x)


def typed_list(w: Where, items: list, line: int) -> Typed:
    """``a b - t c - (either u v) d`` → ((a, (t,)), (b, (t,)), (c, (u, v)), (d, (object,)));
    a type written against its dash (``?x -zone``) is read as ``- zone``."""
    out: list[tuple[str, tuple[str, ...]]] = []
    pending: list[str] = []
    i = 0
    while i < len(items):
        tok = items[i]
        if isinstance(tok, SList):
            raise w.error(tok, "expected a name, found a list")
        if tok == "-" or (tok.startswith("-") and len(tok) > 1):
            if tok == "-":
                if i + 1 >= len(items):
                    raise w.error(tok, "expected a type name after '-'")
                typ = items[i + 1]
                i += 2
            else:
                typ = Sym(tok[1:], tok.line)
                i += 1
            if isinstance(typ, SList):
                if len(typ) < 2 or typ[0] != "either":
                    raise w.error(typ, "expected a type name or '(either t1 t2 ...)' after '-'")
                types = tuple(name_of(w, t, "a type name", typ.line) for t in typ[1:])
            else:
                types = (str(typ),)
            if not pending:
                raise w.error(tok, "'-' with no names before it")
            out.extend((p, types) for p in pending)
            pending = []
            continue
        pending.append(str(tok))
        i += 1
    out.extend((p, ("object",)) for p in pending)
    return tuple(out)


class Expressions:
    """Conditions and effects of one domain, checked against its predicates."""

    def __init__(self, w: Where, dom: Domain) -> None:
        self.w = w
        self.dom = dom

    def term(self, t: object, variables: set[str], line: int) -> str:
        name = name_of(self.w, t, "a term (?variable or object)", line)
        if name.startswith("?") and name not in variables:
            raise self.w.error(t, f"unknown variable {name}")
        return name

    def atom(self, x: SList, variables: set[str]) -> Atom | Equal:
        pred = x[0]
        if isinstance(pred, SList):
            raise self.w.error(x, "expected a predicate name")
        args = tuple(self.term(t, variables, x.line) for t in x[1:])
        if pred == "=":
            if len(args) != 2:
                raise self.w.error(x, "'=' takes two terms")
            return Equal(args[0], args[1], x.line)
        if pred in CONNECTIVES:
            raise self.w.error(x, f"'{pred}' is not allowed here")
        if pred not in self.dom.predicates:
            raise self.w.error(x, f"unknown predicate {pred}")
        if len(args) != self.dom.predicates[pred]:
            raise self.w.error(x, f"{pred} takes {self.dom.predicates[pred]} arguments, "
                               f"found {len(args)}")
        return Atom(str(pred), args, x.line)

    def quantified_variables(self, x: SList, variables: set[str]) -> tuple[Typed, set[str]]:
        if len(x) != 3:
            raise self.w.error(x, f"'{x[0]}' expects a variable list and a body")
        vs = typed_list(self.w, list(expect_list(self.w, x[1], "a variable list", x.line)),
                         x.line)
        for v, types in vs:
            if not v.startswith("?"):
                raise self.w.error(x, f"quantified variable {v} must start with '?'")
            for t in types:
                if t != "object" and t not in self.dom.types:
                    raise self.w.error(x, f"unknown type {t} of {v}")
        return vs, variables | {v for v, _ in vs}

    def formula(self, x: object, variables: set[str], line: int = 0) -> Formula:
        x = expect_list(self.w, x, "a formula in parentheses", line)
        if not x:
            return And((), x.line)
        head = x[0]
        if head == "and":
            return And(tuple(self.formula(y, variables, x.line) for y in x[1:]), x.line)
        if head == "or":
            return Or(tuple(self.formula(y, variables, x.line) for y in x[1:]), x.line)
        if head == "not":
            if len(x) != 2:
                raise self.w.error(x, "'not' takes one formula")
            return Not(self.formula(x[1], variables, x.line), x.line)
        if head == "imply":
            if len(x) != 3:
                raise self.w.error(x, "'imply' takes a condition and a consequence")
            return Imply(self.formula(x[1], variables, x.line),
                         self.formula(x[2], variables, x.line), x.line)
        if head in ("exists", "forall"):
            vs, inner = self.quantified_variables(x, variables)
            return Quantified(head == "forall", vs, self.formula(x[2], inner, x.line), x.line)
        return self.atom(x, variables)

    def effect(self, x: object, variables: set[str], line: int = 0) -> Effect:
        x = expect_list(self.w, x, "an effect in parentheses", line)
        if not x:
            return EffectAnd((), x.line)
        head = x[0]
        if head == "and":
            return EffectAnd(tuple(self.effect(y, variables, x.line) for y in x[1:]), x.line)
        if head == "not":
            if len(x) != 2 or not isinstance(x[1], SList) or not x[1]:
                raise self.w.error(x, "'not' in an effect takes one atom")
            a = self.atom(x[1], variables)
            if isinstance(a, Equal):
                raise self.w.error(x, "an effect cannot change '='")
            return Literal(a, False, x.line)
        if head == "probabilistic":
            return self.probabilistic(x, variables)
        if head == "when":
            if len(x) != 3:
                raise self.w.error(x, "'when' expects a condition and an effect")
            return When(self.formula(x[1], variables, x.line),
                        self.effect(x[2], variables, x.line), x.line)
        if head == "forall":
            vs, inner = self.quantified_variables(x, variables)
            return ForallEffect(vs, self.effect(x[2], inner, x.line), x.line)
        if head in ("increase", "decrease"):
            return self.reward(x)
        a = self.atom(x, variables)
        if isinstance(a, Equal):
            raise self.w.error(x, "an effect cannot change '='")
        return Literal(a, True, x.line)

    def probabilistic(self, x: SList, variables: set[str]) -> Probabilistic:
        items = x[1:]
        if len(items) % 2:
            raise self.w.error(x, "probabilistic expects pairs 'p effect'")
        total = Fraction(0)
        branches = []
        for k in range(0, len(items), 2):
            p = probability(self.w, items[k], x.line)
            total += p
            branches.append((p, self.effect(items[k + 1], variables, x.line)))
        if total > 1 + Fraction(1, 10**9):
            raise self.w.error(x, f"probabilities sum to {float(total):g} > 1")
        return Probabilistic(tuple(branches), x.line)

    def reward(self, x: SList) -> Reward:
        if len(x) != 3:
            raise self.w.error(x, f"'{x[0]}' expects a function and an amount")
        f = x[1]
        fname = f[0] if isinstance(f, SList) and len(f) == 1 else f
        if not isinstance(fname, Sym) or fname not in REWARD_FUNCTIONS:
            raise self.w.error(x, f"'{x[0]}' is supported for (reward) and (total-cost) only")
        amount = number(self.w, x[2], x.line)
        sign = 1 if (x[0] == "increase") == (fname == "reward") else -1
        return Reward(sign * amount, x.line)


def number(w: Where, tok: object, line: int) -> Fraction:
    """A decimal or rational number such as 2, 0.5, .8 or 1/10."""
    if isinstance(tok, SList):
        raise w.error(tok, "expected a number, found a list")
    try:
        return Fraction(str(tok))
    except (ValueError, ZeroDivisionError):
        raise w.error(tok, f"expected a number such as 0.5 or 1/10, found {tok}",
                      line) from None


def probability(w: Where, tok: object, line: int) -> Fraction:
    """A probability in [0, 1]."""
    if isinstance(tok, SList):
        raise w.error(tok, "expected a probability, found a list")
    try:
        p = Fraction(str(tok))
    except (ValueError, ZeroDivisionError):
        raise w.error(tok, f"expected a probability such as 0.5 or 1/10, found {tok}",
                      line) from None
    if p < 0 or p > 1:
        raise w.error(tok, f"probability {tok} is not in [0, 1]", line)
    return p


