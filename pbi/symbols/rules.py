"""Noisy indeterministic deictic (NID) rules and rule sets (Pasula, Zettlemoyer, Kaelbling 2007).

A rule ``r = (a(X…), context φ_r, outcomes {(p_o, changes_o)}, p_noise)`` says: when action
``a`` is applied and φ_r holds under a binding of the action arguments and of the deictic
references (the remaining variables of φ_r), the changes of outcome ``o`` happen with
probability ``p_o``, and with probability ``p_noise`` anything may happen (the noise outcome, of
likelihood ``p_min`` for any successor). Constraints (docs/formats.md, "Rules"):

    Σ_o p_o + p_noise = 1   (within 1e-6),     p_o ≥ 0,  p_noise ≥ 0,

and outcome changes name primitive predicates only. A rule set adds a default rule (no change
with probability 1 − p_noise(default), noise otherwise) for the (s, a) that no rule, or more than
one rule, covers. The likelihood itself is in :mod:`pbi.symbols.likelihood`.

JSON form "pbi-rules/1"::

    {"format": "pbi-rules/1", "p_min": 1e-10, "default": {"p_noise": 0.5},
     "rules": [{"action": "grab(X)", "context": ["on(X,Y)", "-table(Y)"],
                "outcomes": [{"p": 0.7, "changes": ["inhand(X)", "-on(X,Y)"]}],
                "p_noise": 0.3}]}
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass

from pbi.errors import InputError
from pbi.files import read_json
from pbi.symbols.literal import Atom, Comparison, Literal, is_variable, parse_atom, parse_literal
from pbi.symbols.state import (
    DERIVED_FUNCTIONS,
    DERIVED_PREDICATES,
    check_derived_arity,
    write_atomically,
)

FORMAT = "pbi-rules/1"
SUM_TOLERANCE = 1e-6


@dataclass(frozen=True)
class Outcome:
    """One outcome of a rule: with probability ``p`` the literal ``changes`` happen."""

    p: float
    changes: tuple[Literal, ...]


@dataclass(frozen=True)
class Rule:
    """An NID rule. ``context`` is a conjunction of literals and function comparisons."""

    action: Atom
    context: tuple[Literal | Comparison, ...]
    outcomes: tuple[Outcome, ...]
    p_noise: float

    def __getstate__(self) -> dict:
        # leave out what pbi.symbols.likelihood caches on the instance
        return {k: getattr(self, k) for k in ("action", "context", "outcomes", "p_noise")}

    def variables(self) -> tuple[str, ...]:
        """Action argument variables first, then the deictic references in context order."""
        seen = dict.fromkeys(self.action.variables())
        for lit in self.context:
            for v in lit.variables():
                seen.setdefault(v, None)
        return tuple(seen)

    def deictic_references(self) -> tuple[str, ...]:
        """The variables of the context that are not action arguments."""
        args = set(self.action.args)
        return tuple(v for v in self.variables() if v not in args)

    def n_literals(self) -> int:
        """The size of the rule in the learner's penalty: context literals plus outcome changes."""
        return len(self.context) + sum(len(o.changes) for o in self.outcomes)

    def to_json(self) -> dict:
        return {
            "action": str(self.action),
            "context": [str(c) for c in self.context],
            "outcomes": [{"p": o.p, "changes": [str(c) for c in o.changes]}
                         for o in self.outcomes],
            "p_noise": self.p_noise,
        }

    @classmethod
    def from_json(cls, obj: object, where: str = "") -> Rule:
        """Read and validate one rule; errors name ``where`` and the field."""
        if not isinstance(obj, dict):
            raise InputError(where, "expected a rule object with action, context, outcomes and "
                                    "p_noise")
        _no_unknown(obj, {"action", "context", "outcomes", "p_noise"}, where)
        for key in ("action", "context", "outcomes", "p_noise"):
            if key not in obj:
                raise InputError(where, f"missing field {key!r}")
        action = _rule_action(obj["action"], f"{where}.action")
        if not isinstance(obj["context"], list):
            raise InputError(f"{where}.context", "expected a list of literals")
        context = [_context_literal(text, f"{where}.context[{i}]")
                   for i, text in enumerate(obj["context"])]
        known = set(action.variables())
        for lit in context:
            known.update(lit.variables())
        p_noise = _probability(obj["p_noise"], f"{where}.p_noise")
        if not isinstance(obj["outcomes"], list):
            raise InputError(f"{where}.outcomes", "expected a list of outcomes")
        outcomes = [_outcome(o, f"{where}.outcomes[{i}]", known)
                    for i, o in enumerate(obj["outcomes"])]
        total = sum(o.p for o in outcomes) + p_noise
        if abs(total - 1.0) > SUM_TOLERANCE:
            raise InputError(f"{where}.outcomes", f"the outcome probabilities and p_noise sum to "
                                                  f"{total:.9g}; expected 1 (within 1e-6)")
        return cls(action, tuple(context), tuple(outcomes), p_noise)

    def __str__(self) -> str:
        lines = [f"{self.action} : {', '.join(str(c) for c in self.context) or 'true'}"]
        for o in self.outcomes:
            changes = ", ".join(str(c) for c in o.changes) or "no change"
            lines.append(f"  {o.p:.3f}  {changes}")
        lines.append(f"  {self.p_noise:.3f}  noise")
        return "\n".join(lines)


def _rule_action(text: object, where: str) -> Atom:
    """A rule's action: an atom of a primitive symbol whose variables are distinct."""
    action = parse_atom(text, where)
    if action.name in DERIVED_PREDICATES or action.name in DERIVED_FUNCTIONS:
        raise InputError(where, f"{action.name} is a derived symbol, not an action")
    args_seen: set[str] = set()
    for a in action.args:
        if is_variable(a) and a in args_seen:
            raise InputError(where, f"variable {a} appears twice in {action}; all "
                                    "variables bind to distinct objects")
        args_seen.add(a)
    return action


def _context_literal(text: object, w: str) -> Literal | Comparison:
    """A literal of a rule's context: a predicate literal or a function's comparison."""
    lit = parse_literal(text, w)
    atom = lit.term if isinstance(lit, Comparison) else lit.atom
    check_derived_arity(atom, w)
    if isinstance(lit, Literal) and atom.name in DERIVED_FUNCTIONS:
        raise InputError(w, f"{atom.name} is a function; compare it with an integer, such "
                            f"as {atom}>0")
    if isinstance(lit, Comparison) and atom.name in DERIVED_PREDICATES:
        raise InputError(w, f"{atom.name} is a predicate and cannot be compared with a "
                            "number")
    return lit


def _outcome(o: object, w: str, known: set[str]) -> Outcome:
    """An outcome of a rule whose action and context bind the variables ``known``."""
    if not isinstance(o, dict):
        raise InputError(w, "expected an outcome object with p and changes")
    _no_unknown(o, {"p", "changes"}, w)
    for key in ("p", "changes"):
        if key not in o:
            raise InputError(w, f"missing field {key!r}")
    p = _probability(o["p"], f"{w}.p")
    if not isinstance(o["changes"], list):
        raise InputError(f"{w}.changes", "expected a list of literals")
    changes: list[Literal] = []
    for j, text in enumerate(o["changes"]):
        wc = f"{w}.changes[{j}]"
        lit = parse_literal(text, wc)
        if isinstance(lit, Comparison):
            raise InputError(wc, f"outcomes change predicates only, not function values: "
                                 f"{text!r}")
        if lit.atom.name in DERIVED_PREDICATES or lit.atom.name in DERIVED_FUNCTIONS:
            raise InputError(wc, f"{lit.atom.name} is a derived symbol; outcomes change "
                                 "primitive predicates only")
        unbound = [v for v in lit.variables() if v not in known]
        if unbound:
            raise InputError(wc, f"variable {unbound[0]} of {text!r} is neither an action "
                                 "argument nor in the context")
        if lit.negated() in changes:
            raise InputError(wc, f"{text!r} contradicts another change of this outcome")
        changes.append(lit)
    return Outcome(p, tuple(changes))


@dataclass(frozen=True)
class RuleSet:
    """Rules plus the default rule's noise probability and the noise likelihood ``p_min``."""

    rules: tuple[Rule, ...]
    default_p_noise: float
    p_min: float

    def to_json(self) -> dict:
        return {
            "format": FORMAT,
            "p_min": self.p_min,
            "default": {"p_noise": self.default_p_noise},
            "rules": [r.to_json() for r in self.rules],
        }

    @classmethod
    def from_json(cls, obj: object, where: str = "") -> RuleSet:
        """Read and validate a "pbi-rules/1" object; errors name ``where`` and the field."""
        pre = f"{where}: " if where else ""
        if not isinstance(obj, dict):
            raise InputError(where, f"expected a {FORMAT} object")
        _no_unknown(obj, {"format", "p_min", "default", "rules"}, where)
        for key in ("format", "p_min", "default", "rules"):
            if key not in obj:
                raise InputError(where, f"missing field {key!r}")
        if obj["format"] != FORMAT:
            raise InputError(f"{pre}format", f"expected {FORMAT!r}, got {obj['format']!r}")
        p_min = _probability(obj["p_min"], f"{pre}p_min")
        default = obj["default"]
        if not isinstance(default, dict) or "p_noise" not in default:
            raise InputError(f"{pre}default", 'expected an object {"p_noise": P}')
        _no_unknown(default, {"p_noise"}, f"{pre}default")
        p_noise = _probability(default["p_noise"], f"{pre}default.p_noise")
        if not isinstance(obj["rules"], list):
            raise InputError(f"{pre}rules", "expected a list of rules")
        rules = tuple(Rule.from_json(r, f"{pre}rules[{i}]") for i, r in enumerate(obj["rules"]))
        return cls(rules, p_noise, p_min)

    def __str__(self) -> str:
        head = f"# {len(self.rules)} rules, default p_noise {self.default_p_noise:g}, " \
               f"p_min {self.p_min:g}"
        return "\n\n".join([head, *(str(r) for r in self.rules)])


def _no_unknown(obj: dict, allowed: set[str], where: str) -> None:
    unknown = sorted(set(obj) - allowed)
    if unknown:
        raise InputError(where, f"unknown field(s) {unknown}; expected only {sorted(allowed)}")


def _probability(v: object, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise InputError(where, f"expected a number between 0 and 1, got {v!r}")
    if v < 0 or v > 1:
        raise InputError(where, f"expected a probability between 0 and 1, got {v!r}")
    return float(v)


def load_rules(path: str | os.PathLike) -> RuleSet:
    """Read a "pbi-rules/1" file; errors name the file and field (``rules[2].outcomes[0].p``)."""
    return RuleSet.from_json(read_json(path), str(path))


def dumps_rules(rules: RuleSet) -> str:
    """The "pbi-rules/1" text of a rule set, one rule per line block."""
    obj = rules.to_json()
    body = ",\n  ".join(json.dumps(r) for r in obj["rules"])
    return (
        "{" + f'"format": {json.dumps(FORMAT)},\n "p_min": {json.dumps(obj["p_min"])},\n'
        f' "default": {json.dumps(obj["default"])},\n'
        f' "rules": [' + ("\n  " + body + "\n " if body else "") + "]}\n"
    )


def save_rules(rules: RuleSet, path: str | os.PathLike) -> None:
    """Write a "pbi-rules/1" file atomically."""
    write_atomically(path, dumps_rules(rules))
