"""A reader for the PPDDL subset of the 2008 probabilistic planning competition, grounded into
the planning model of :mod:`pbi.reasoning.ground`.

Supported (what the competition's exploding blocksworld and triangle tireworld use):

- ``(define (domain N) …)`` with ``:requirements`` (``:strips :typing :equality
  :negative-preconditions :probabilistic-effects :conditional-effects :rewards :adl``; an
  unsupported construct is reported where it is used), ``:types`` with ``- parent``,
  ``:constants``, ``:predicates`` and ``:action`` with ``:parameters``, ``:precondition`` and
  ``:effect``;
- preconditions and ``when`` conditions: conjunctions (``and``) of atoms, negated atoms
  (``not``) and equalities ``(= ?x ?y)``;
- effects: ``and``, atoms, ``(not atom)``, ``(probabilistic p1 e1 p2 e2 …)`` with decimal or
  rational (``1/10``) probabilities whose remainder is "no effect", and ``(when cond e)``;
  ``(increase (reward) n)`` and ``(decrease …)`` are read and ignored;
- ``(define (problem N) (:domain D) (:objects …) (:init …) (:goal (and …)))``;
  ``:goal-reward`` and ``:metric`` are read and ignored.

Names are case-insensitive (folded to lower case); ``;`` starts a comment. Every error names the
file and line.

Grounding: parameters are bound to objects of their type (pairwise equal bindings allowed, as in
PDDL, unless the precondition says ``(not (= ?x ?y))``); predicates that no effect mentions are
*static* and evaluated against ``:init`` (ground actions whose static preconditions fail are
dropped). A ground action whose effect has conditional parts with dynamic conditions C_1..C_m
is split into ground rules, one per case of a disjoint partition of the condition truth values:
C_i true, or its j-th literal the first one false (¬l_1, l_1∧¬l_2, …). Each case's context is
the precondition conjoined with the case literals, and its outcome distribution the product of
the independent ``probabilistic`` parts. The cases of one action are mutually exclusive, so the
model is ``exclusive``. Ground rules that cannot hold in any state reachable from ``:init`` (by
relaxed reachability) are pruned.
"""

from __future__ import annotations

import itertools
import logging
import re
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

from pbi.errors import InputError
from pbi.reasoning.ground import GroundModel, GroundOutcome, GroundRule, relaxed_reachable_rules

log = logging.getLogger(__name__)

MAX_CASES = 4096
KNOWN_REQUIREMENTS = {
    ":strips", ":typing", ":equality", ":negative-preconditions", ":probabilistic-effects",
    ":conditional-effects", ":rewards", ":adl",
}


# ---- s-expressions --------------------------------------------------------------------------
class Sym(str):
    """A symbol with the line it was read on."""

    line: int

    def __new__(cls, text: str, line: int) -> Sym:
        s = super().__new__(cls, text)
        s.line = line
        return s


class SList(list):
    """A parenthesised list with the line of its opening parenthesis."""

    def __init__(self, items: list, line: int):
        super().__init__(items)
        self.line = line


_TOKEN = re.compile(r"\(|\)|[^\s()]+")


def parse_sexpr(text: str, name: str = "") -> SList:
    """Parse one s-expression (the whole text); errors name ``name`` and the line."""
    stack: list[SList] = []
    result: SList | None = None
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split(";", 1)[0]
        for m in _TOKEN.finditer(line):
            tok = m.group(0)
            if result is not None:
                raise InputError(f"{name}:{lineno}", f"unexpected text {tok!r} after the "
                                 "closing parenthesis of the definition")
            if tok == "(":
                stack.append(SList([], lineno))
            elif tok == ")":
                if not stack:
                    raise InputError(f"{name}:{lineno}", "unbalanced ')': expected '(' first")
                done = stack.pop()
                if stack:
                    stack[-1].append(done)
                else:
                    result = done
            else:
                if not stack:
                    raise InputError(f"{name}:{lineno}",
                                     f"unexpected symbol {tok!r}: expected '(define ...'")
                stack[-1].append(Sym(tok.lower(), lineno))
    if stack:
        raise InputError(f"{name}:{stack[-1].line}",
                         "'(' opened here is never closed: expected ')'")
    if result is None:
        raise InputError(f"{name}:1", "empty file: expected '(define ...)'")
    return result


def _line(x, default: int = 0) -> int:
    return getattr(x, "line", default)


# ---- domain and problem ---------------------------------------------------------------------
@dataclass(frozen=True)
class Action:
    name: str
    parameters: tuple[tuple[str, str], ...]
    precondition: object
    effect: object
    line: int


@dataclass
class Domain:
    name: str
    path: str
    requirements: tuple[str, ...] = ()
    types: dict[str, str] = field(default_factory=dict)
    constants: dict[str, str] = field(default_factory=dict)
    predicates: dict[str, int] = field(default_factory=dict)
    actions: list[Action] = field(default_factory=list)


@dataclass
class Problem:
    name: str
    path: str
    domain: str
    objects: dict[str, str] = field(default_factory=dict)
    init: set[tuple[str, ...]] = field(default_factory=set)
    goal: list[tuple[bool, tuple[str, ...]]] = field(default_factory=list)


def _expect_list(x, where: str, what: str) -> SList:
    if not isinstance(x, SList):
        raise InputError(where, f"expected {what}, found {x!r}")
    return x


def _typed_list(items: list, where: str) -> list[tuple[str, str]]:
    """``a b - t c`` → [(a, t), (b, t), (c, object)]."""
    out: list[tuple[str, str]] = []
    pending: list[str] = []
    i = 0
    while i < len(items):
        tok = items[i]
        if isinstance(tok, SList):
            raise InputError(f"{where}:{tok.line}", "expected a name, found a list")
        if tok == "-":
            if i + 1 >= len(items) or isinstance(items[i + 1], SList):
                raise InputError(f"{where}:{tok.line}", "expected a type name after '-'")
            if items[i + 1] == "either":
                raise InputError(f"{where}:{tok.line}", "'either' types are not supported")
            out.extend((p, str(items[i + 1])) for p in pending)
            pending = []
            i += 2
            continue
        pending.append(str(tok))
        i += 1
    out.extend((p, "object") for p in pending)
    return out


def _read_file(path: str | Path) -> tuple[SList, str]:
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(str(path), f"cannot read the file ({exc.strerror})") from exc
    name = p.name
    tree = parse_sexpr(text, name)
    if not tree or tree[0] != "define" or len(tree) < 2 or not isinstance(tree[1], SList):
        raise InputError(f"{name}:{tree.line}", "expected '(define (domain NAME) ...)' or "
                         "'(define (problem NAME) ...)'")
    return tree, name


def parse_domain(path: str | Path) -> Domain:
    tree, name = _read_file(path)
    head = tree[1]
    if len(head) != 2 or head[0] != "domain":
        raise InputError(f"{name}:{head.line}", "expected '(domain NAME)'")
    dom = Domain(name=str(head[1]), path=name)
    for sec in tree[2:]:
        sec = _expect_list(sec, f"{name}:{_line(sec, tree.line)}", "a '(:section ...)'")
        if not sec or isinstance(sec[0], SList):
            raise InputError(f"{name}:{sec.line}", "expected a section keyword such as :action")
        key = sec[0]
        where = f"{name}:{sec.line}"
        if key == ":requirements":
            for r in sec[1:]:
                if r not in KNOWN_REQUIREMENTS:
                    raise InputError(f"{name}:{_line(r, sec.line)}",
                                     f"requirement {r} is not supported; expected some of "
                                     + " ".join(sorted(KNOWN_REQUIREMENTS)))
            dom.requirements = tuple(str(r) for r in sec[1:])
        elif key == ":types":
            for t, parent in _typed_list(list(sec[1:]), name):
                dom.types[t] = parent
        elif key == ":constants":
            for c, t in _typed_list(list(sec[1:]), name):
                dom.constants[c] = t
        elif key == ":predicates":
            for p in sec[1:]:
                p = _expect_list(p, f"{name}:{_line(p, sec.line)}", "a predicate '(name ?x ...)'")
                if not p or isinstance(p[0], SList):
                    raise InputError(f"{name}:{p.line}", "expected a predicate name")
                dom.predicates[str(p[0])] = len(_typed_list(list(p[1:]), name))
        elif key == ":action":
            dom.actions.append(_parse_action(sec, name))
        elif key == ":functions":
            continue
        else:
            raise InputError(where, f"unknown domain section {key}; expected :requirements, "
                             ":types, :constants, :predicates or :action")
    for a in dom.actions:
        _check_formula(a.precondition, dom, {v for v, _ in a.parameters}, name, effect=False)
        _check_formula(a.effect, dom, {v for v, _ in a.parameters}, name, effect=True)
    return dom


def _parse_action(sec: SList, name: str) -> Action:
    if len(sec) < 2 or isinstance(sec[1], SList):
        raise InputError(f"{name}:{sec.line}", "expected an action name after :action")
    params: list[tuple[str, str]] = []
    pre: object = SList([], sec.line)
    eff: object = SList([], sec.line)
    i = 2
    while i < len(sec):
        key = sec[i]
        if isinstance(key, SList) or i + 1 >= len(sec):
            raise InputError(f"{name}:{_line(key, sec.line)}",
                             "expected ':parameters', ':precondition' or ':effect' and a value")
        val = sec[i + 1]
        if key == ":parameters":
            val = _expect_list(val, f"{name}:{_line(val, key.line)}", "a parameter list")
            params = _typed_list(list(val), name)
            for v, _ in params:
                if not v.startswith("?"):
                    raise InputError(f"{name}:{val.line}", f"parameter {v} must start with '?'")
        elif key == ":precondition":
            pre = val
        elif key == ":effect":
            eff = val
        else:
            raise InputError(f"{name}:{key.line}", f"unknown action key {key}; expected "
                             ":parameters, :precondition or :effect")
        i += 2
    return Action(str(sec[1]), tuple(params), pre, eff, sec.line)


def _check_atom(x: SList, dom: Domain, variables: set[str], name: str) -> None:
    pred = x[0]
    if isinstance(pred, SList):
        raise InputError(f"{name}:{x.line}", "expected a predicate name")
    if pred == "=":
        if len(x) != 3:
            raise InputError(f"{name}:{x.line}", "'=' takes two terms")
    elif pred not in dom.predicates:
        raise InputError(f"{name}:{x.line}", f"unknown predicate {pred}")
    elif len(x) - 1 != dom.predicates[pred]:
        raise InputError(f"{name}:{x.line}", f"{pred} takes {dom.predicates[pred]} arguments, "
                         f"found {len(x) - 1}")
    for t in x[1:]:
        if isinstance(t, SList):
            raise InputError(f"{name}:{t.line}", "expected a term (?variable or object)")
        if t.startswith("?") and t not in variables:
            raise InputError(f"{name}:{t.line}", f"unknown variable {t}")


def _check_formula(x, dom: Domain, variables: set[str], name: str, effect: bool) -> None:
    if not isinstance(x, SList):
        raise InputError(f"{name}:{_line(x)}", f"expected a formula in parentheses, found {x!r}")
    if not x:
        return
    head = x[0]
    if head == "and":
        for y in x[1:]:
            _check_formula(y, dom, variables, name, effect)
    elif head == "not":
        if len(x) != 2 or not isinstance(x[1], SList) or not x[1] or x[1][0] in (
                "and", "not", "or", "when", "probabilistic"):
            raise InputError(f"{name}:{x.line}", "'not' must hold a single atom in this subset")
        _check_atom(x[1], dom, variables, name)
        if effect and x[1][0] == "=":
            raise InputError(f"{name}:{x.line}", "an effect cannot change '='")
    elif effect and head == "probabilistic":
        items = x[1:]
        if len(items) % 2:
            raise InputError(f"{name}:{x.line}", "probabilistic expects pairs 'p effect'")
        total = Fraction(0)
        for k in range(0, len(items), 2):
            p = _probability(items[k], name, x.line)
            total += p
            _check_formula(items[k + 1], dom, variables, name, effect)
        if total > 1 + Fraction(1, 10**9):
            raise InputError(f"{name}:{x.line}", f"probabilities sum to {float(total):g} > 1")
    elif effect and head == "when":
        if len(x) != 3:
            raise InputError(f"{name}:{x.line}", "'when' expects a condition and an effect")
        _check_formula(x[1], dom, variables, name, effect=False)
        _check_formula(x[2], dom, variables, name, effect)
    elif effect and head in ("increase", "decrease"):
        return
    elif head in ("or", "imply", "exists", "forall", "when", "probabilistic", "oneof"):
        raise InputError(f"{name}:{x.line}", f"'{head}' is not supported here; this reader "
                         "takes conjunctions of (negated) atoms in conditions and and/not/"
                         "probabilistic/when in effects")
    else:
        if head == "=" and effect:
            raise InputError(f"{name}:{x.line}", "an effect cannot change '='")
        _check_atom(x, dom, variables, name)


def _probability(tok, name: str, line: int) -> Fraction:
    if isinstance(tok, SList):
        raise InputError(f"{name}:{tok.line}", "expected a probability, found a list")
    try:
        p = Fraction(str(tok))
    except (ValueError, ZeroDivisionError):
        raise InputError(f"{name}:{_line(tok, line)}",
                         f"expected a probability such as 0.5 or 1/10, found {tok}") from None
    if p < 0 or p > 1:
        raise InputError(f"{name}:{_line(tok, line)}", f"probability {tok} is not in [0, 1]")
    return p


def parse_problem(path: str | Path, domain: Domain) -> Problem:
    tree, name = _read_file(path)
    head = tree[1]
    if len(head) != 2 or head[0] != "problem":
        raise InputError(f"{name}:{head.line}", "expected '(problem NAME)'")
    prob = Problem(name=str(head[1]), path=name, domain="")
    have_goal = False
    for sec in tree[2:]:
        sec = _expect_list(sec, f"{name}:{_line(sec, tree.line)}", "a '(:section ...)'")
        if not sec or isinstance(sec[0], SList):
            raise InputError(f"{name}:{sec.line}", "expected a section keyword such as :init")
        key = sec[0]
        if key == ":domain":
            if len(sec) != 2:
                raise InputError(f"{name}:{sec.line}", "expected '(:domain NAME)'")
            prob.domain = str(sec[1])
            if prob.domain != domain.name:
                raise InputError(f"{name}:{sec.line}", f"problem is for domain {prob.domain}, "
                                 f"but the domain file defines {domain.name}")
        elif key == ":objects":
            for o, t in _typed_list(list(sec[1:]), name):
                if t != "object" and t not in domain.types:
                    raise InputError(f"{name}:{sec.line}", f"unknown type {t} of object {o}")
                prob.objects[o] = t
        elif key == ":init":
            for a in sec[1:]:
                a = _expect_list(a, f"{name}:{_line(a, sec.line)}", "a ground atom")
                _check_atom(a, domain, set(), name)
                prob.init.add(tuple(str(t) for t in a))
        elif key == ":goal":
            if len(sec) != 2:
                raise InputError(f"{name}:{sec.line}", "expected '(:goal FORMULA)'")
            g = sec[1]
            _check_formula(g, domain, set(), name, effect=False)
            prob.goal = _conjunction(g)
            have_goal = True
        elif key in (":requirements", ":goal-reward", ":metric", ":horizon"):
            continue
        else:
            raise InputError(f"{name}:{sec.line}", f"unknown problem section {key}; expected "
                             ":domain, :objects, :init or :goal")
    if not have_goal:
        raise InputError(f"{name}:{tree.line}", "the problem has no (:goal ...)")
    known = set(prob.objects) | set(domain.constants)
    for atom in prob.init | {a for _, a in prob.goal}:
        for t in atom[1:]:
            if t not in known:
                raise InputError(name, f"object {t} in {atom_name(atom)} is not declared")
    return prob


def _conjunction(x) -> list[tuple[bool, tuple[str, ...]]]:
    """A checked condition as (positive, atom) pairs; atoms are tuples (pred, args...)."""
    if not x:
        return []
    if x[0] == "and":
        out: list[tuple[bool, tuple[str, ...]]] = []
        for y in x[1:]:
            out.extend(_conjunction(y))
        return out
    if x[0] == "not":
        return [(False, tuple(str(t) for t in x[1]))]
    return [(True, tuple(str(t) for t in x))]


def atom_name(atom: tuple[str, ...]) -> str:
    """("on", "b1", "b2") → "on(b1,b2)"."""
    return f"{atom[0]}({','.join(atom[1:])})"


# ---- grounding ------------------------------------------------------------------------------
@dataclass(frozen=True)
class GroundProblem:
    """A PPDDL problem grounded: the model, the initial exact state and the goal literals."""

    model: GroundModel
    initial: int
    goal_pos: tuple[int, ...]
    goal_neg: tuple[int, ...]
    name: str
    goal_possible: bool = True


def _subtypes(domain: Domain) -> dict[str, set[str]]:
    """type → the set of its subtypes (itself included)."""
    out: dict[str, set[str]] = {"object": {"object"}}
    for t in domain.types:
        out.setdefault(t, {t})
    for t in list(domain.types):
        seen = set()
        p = t
        while p in domain.types and p not in seen:
            seen.add(p)
            p = domain.types[p]
            out.setdefault(p, {p}).add(t)
        out["object"].add(t)
    return out


def _effect_predicates(x, acc: set[str]) -> None:
    if not isinstance(x, SList) or not x:
        return
    head = x[0]
    if head == "and":
        for y in x[1:]:
            _effect_predicates(y, acc)
    elif head == "not":
        acc.add(str(x[1][0]))
    elif head == "probabilistic":
        for y in x[2::2]:
            _effect_predicates(y, acc)
    elif head == "when":
        _effect_predicates(x[2], acc)
    elif head in ("increase", "decrease"):
        return
    else:
        acc.add(str(head))


class _Grounder:
    def __init__(self, domain: Domain, problem: Problem):
        self.domain = domain
        self.problem = problem
        self.dynamic: set[str] = set()
        for a in domain.actions:
            _effect_predicates(a.effect, self.dynamic)
        self.objects: dict[str, str] = dict(domain.constants)
        self.objects.update(problem.objects)
        self.atoms: dict[tuple[str, ...], int] = {}
        for a in sorted(problem.init):
            if a[0] in self.dynamic:
                self.atom(a)
        for _, a in problem.goal:
            if a[0] in self.dynamic:
                self.atom(a)

    def atom(self, a: tuple[str, ...]) -> int:
        i = self.atoms.get(a)
        if i is None:
            i = self.atoms[a] = len(self.atoms)
        return i

    def static_holds(self, positive: bool, a: tuple[str, ...]) -> bool:
        truth = (a[1] == a[2]) if a[0] == "=" else (a in self.problem.init)
        return truth == positive

    def bindings(self, action: Action):
        sub = _subtypes(self.domain)
        domains = []
        for _, t in action.parameters:
            types = sub.get(t, {t})
            domains.append(sorted(o for o, ot in self.objects.items() if ot in types))
        pre = _conjunction(action.precondition)
        static = [(pos, a) for pos, a in pre if a[0] == "=" or a[0] not in self.dynamic]
        names = [v for v, _ in action.parameters]
        # check each static literal as soon as its variables are bound
        last = []
        for _, a in static:
            idx = [names.index(t) for t in a[1:] if t.startswith("?")]
            last.append(max(idx) if idx else -1)
        binding: dict[str, str] = {}

        def ok_at(k: int) -> bool:
            for (pos, a), lk in zip(static, last, strict=True):
                if lk == k and not self.static_holds(pos, _subst(a, binding)):
                    return False
            return True

        if not ok_at(-1):
            return

        def rec(k: int):
            if k == len(names):
                yield dict(binding)
                return
            for o in domains[k]:
                binding[names[k]] = o
                if ok_at(k):
                    yield from rec(k + 1)
            binding.pop(names[k], None)

        yield from rec(0)

    def literals(self, cond: list[tuple[bool, tuple[str, ...]]], binding: dict[str, str]):
        """Ground a condition: None if a static literal fails, else (pos, neg) atom indices."""
        pos: set[int] = set()
        neg: set[int] = set()
        for positive, a in cond:
            g = _subst(a, binding)
            if g[0] == "=" or g[0] not in self.dynamic:
                if not self.static_holds(positive, g):
                    return None
                continue
            (pos if positive else neg).add(self.atom(g))
        if pos & neg:
            return None
        return pos, neg


def _subst(a: tuple[str, ...], binding: dict[str, str]) -> tuple[str, ...]:
    return (a[0],) + tuple(binding.get(t, t) for t in a[1:])


@dataclass(frozen=True)
class _Eff:
    """A ground effect tree: kind in 'and', 'lit', 'prob', 'when'."""

    kind: str
    items: tuple = ()
    positive: bool = True
    atom: int = -1
    probs: tuple[Fraction, ...] = ()
    cond: int = -1


def _ground_effect(g: _Grounder, x, binding, conds: list) -> _Eff | None:
    if not x:
        return None
    head = x[0]
    if head == "and":
        items = tuple(e for e in (_ground_effect(g, y, binding, conds) for y in x[1:]) if e)
        return _Eff("and", items) if items else None
    if head == "not":
        return _Eff("lit", positive=False, atom=g.atom(_subst(tuple(map(str, x[1])), binding)))
    if head == "probabilistic":
        probs = []
        items = []
        for k in range(1, len(x), 2):
            probs.append(Fraction(str(x[k])))
            items.append(_ground_effect(g, x[k + 1], binding, conds))
        return _Eff("prob", tuple(items), probs=tuple(probs))
    if head == "when":
        lits = g.literals(_conjunction(x[1]), binding)
        if lits is None:
            return None
        body = _ground_effect(g, x[2], binding, conds)
        if body is None:
            return None
        if not lits[0] and not lits[1]:
            return body
        key = (frozenset(lits[0]), frozenset(lits[1]))
        if key not in conds:
            conds.append(key)
        return _Eff("when", (body,), cond=conds.index(key))
    if head in ("increase", "decrease"):
        return None
    return _Eff("lit", positive=True, atom=g.atom(_subst(tuple(map(str, x)), binding)))


Dist = dict[tuple[frozenset[int], frozenset[int]], Fraction]


def _distribution(e: _Eff | None, truth: tuple[bool, ...]) -> Dist:
    empty = (frozenset(), frozenset())
    if e is None:
        return {empty: Fraction(1)}
    if e.kind == "lit":
        return {(frozenset([e.atom]), frozenset()) if e.positive
                else (frozenset(), frozenset([e.atom])): Fraction(1)}
    if e.kind == "when":
        return _distribution(e.items[0], truth) if truth[e.cond] else {empty: Fraction(1)}
    if e.kind == "prob":
        out: Dist = {}
        rest = Fraction(1)
        for p, item in zip(e.probs, e.items, strict=True):
            rest -= p
            for k, q in _distribution(item, truth).items():
                out[k] = out.get(k, Fraction(0)) + p * q
        if rest > 0:
            out[empty] = out.get(empty, Fraction(0)) + rest
        return out
    out = {empty: Fraction(1)}
    for item in e.items:
        d = _distribution(item, truth)
        nxt: Dist = {}
        for (a1, d1), p1 in out.items():
            for (a2, d2), p2 in d.items():
                k = (a1 | a2, d1 | d2)
                nxt[k] = nxt.get(k, Fraction(0)) + p1 * p2
        out = nxt
    return out


def _cases(conds: list[tuple[frozenset[int], frozenset[int]]]):
    """Disjoint cases over the conditions: (truth tuple, extra pos, extra neg)."""
    per_cond = []
    for pos, neg in conds:
        lits = [(True, i) for i in sorted(pos)] + [(False, i) for i in sorted(neg)]
        options = [(True, frozenset(pos), frozenset(neg))]
        for j, (positive, i) in enumerate(lits):
            before = lits[:j]
            p = {k for s, k in before if s}
            n = {k for s, k in before if not s}
            (n if positive else p).add(i)
            options.append((False, frozenset(p), frozenset(n)))
        per_cond.append(options)
    for combo in itertools.product(*per_cond):
        truth = tuple(c[0] for c in combo)
        pos = frozenset().union(*(c[1] for c in combo)) if combo else frozenset()
        neg = frozenset().union(*(c[2] for c in combo)) if combo else frozenset()
        if not pos & neg:
            yield truth, pos, neg


def ground_problem(domain: Domain, problem: Problem) -> GroundProblem:
    """Ground a parsed domain and problem into a :class:`GroundProblem` (see module docs)."""
    g = _Grounder(domain, problem)
    candidates = []  # (action name, pos, neg, outcomes)
    for action in domain.actions:
        pre = _conjunction(action.precondition)
        for binding in g.bindings(action):
            lits = g.literals(pre, binding)
            if lits is None:
                continue
            conds: list = []
            eff = _ground_effect(g, action.effect, binding, conds)
            n_cases = 1
            for pos, neg in conds:
                n_cases *= 1 + len(pos) + len(neg)
            if n_cases > MAX_CASES:
                raise InputError(f"{domain.path}:{action.line}", f"action {action.name} splits "
                                 f"into {n_cases} condition cases (more than {MAX_CASES})")
            label = f"{action.name}({','.join(binding[v] for v, _ in action.parameters)})"
            for truth, cpos, cneg in _cases(conds):
                pos = lits[0] | cpos
                neg = lits[1] | cneg
                if pos & neg:
                    continue
                dist = _distribution(eff, truth)
                outs = tuple(GroundOutcome(float(p), tuple(sorted(a)), tuple(sorted(d - a)))
                             for (a, d), p in sorted(dist.items(), key=lambda kv: -kv[1]) if p > 0)
                candidates.append((label, tuple(sorted(pos)), tuple(sorted(neg)), outs))
    atoms = sorted(g.atoms, key=g.atoms.get)
    names = [atom_name(a) for a in atoms]
    initial = 0
    for a in problem.init:
        if a in g.atoms:
            initial |= 1 << g.atoms[a]
    keep = relaxed_reachable_rules(len(names), [(c[1], c[2], c[3]) for c in candidates], initial)
    kept = [c for c, k in zip(candidates, keep, strict=True) if k]
    actions = sorted({c[0] for c in kept})
    aidx = {a: i for i, a in enumerate(actions)}
    kept.sort(key=lambda c: aidx[c[0]])
    rules = tuple(GroundRule(aidx[c[0]], c[1], c[2], c[3], 0.0, k, c[0])
                  for k, c in enumerate(kept))
    model = GroundModel(objects=tuple(sorted(g.objects)), atoms=tuple(names), derived=(),
                        actions=tuple(actions), rules=rules, default_p_noise=0.0, exclusive=True)
    gpos: list[int] = []
    gneg: list[int] = []
    possible = True
    for positive, a in problem.goal:
        if a[0] == "=" or a[0] not in g.dynamic:
            if not g.static_holds(positive, a):
                log.warning("goal literal %s can never hold", atom_name(a))
                possible = False
            continue
        (gpos if positive else gneg).append(g.atoms[a])
    log.info("grounded %s: %d atoms, %d actions, %d ground rules (%d pruned)", problem.name,
             len(names), len(actions), len(rules), len(candidates) - len(kept))
    return GroundProblem(model, initial, tuple(gpos), tuple(gneg), problem.name, possible)


def load_ppddl(domain_path: str | Path, problem_path: str | Path) -> GroundProblem:
    """Read and ground a PPDDL domain and problem file."""
    domain = parse_domain(domain_path)
    problem = parse_problem(problem_path, domain)
    return ground_problem(domain, problem)
