"""S-expressions to typed PPDDL domains and problems (:mod:`pbi.reasoning.ppddl.syntax`).

The language of the 2006 and 2008 probabilistic planning competitions (PPDDL 1.0, Younes and
Littman 2004, as the competitions used it):

- ``(define (domain N) …)`` with ``:requirements`` (:data:`KNOWN_REQUIREMENTS`), ``:types``
  (hierarchies, ``either``), ``:constants``, ``:predicates``, ``:functions`` (only ``reward``
  and ``total-cost`` are meaningful) and ``:action`` with ``:parameters``, ``:precondition``
  and ``:effect``;
- conditions built from atoms, ``=``, ``not``, ``and``, ``or``, ``imply``, ``exists`` and
  ``forall``;
- effects built from atoms, ``(not atom)``, ``and``, ``(probabilistic p1 e1 …)`` (decimal or
  rational probabilities summing to at most 1, the remainder "no effect"; nested),
  ``(when cond e)``, ``(forall (vars) e)`` and ``(increase|decrease (reward) n)`` (also
  ``reward`` without parentheses, and ``(increase (total-cost) n)`` as a cost);
- ``(define (problem N) (:domain D) (:objects …) (:init …) (:goal …) (:goal-reward n)
  (:metric maximize (reward)))``, ``:horizon`` is read and ignored;
- a file may hold several definitions (a domain and its problem in one file).

Names are case-insensitive (folded to lower case); ``;`` starts a comment. Every error names
the file and line.
"""

from __future__ import annotations

from pathlib import Path

from pbi.errors import InputError
from pbi.reasoning.ppddl.expressions import (
    Expressions,
    Where,
    expect_list,
    name_of,
    number,
    typed_list,
)
from pbi.reasoning.ppddl.sexpr import SList, Sym, parse_sexprs
from pbi.reasoning.ppddl.syntax import (
    Action,
    And,
    Atom,
    Domain,
    EffectAnd,
    Equal,
    Formula,
    Imply,
    Not,
    Or,
    Problem,
    Typed,
)

KNOWN_REQUIREMENTS = frozenset({
    ":strips", ":typing", ":equality", ":negative-preconditions", ":disjunctive-preconditions",
    ":existential-preconditions", ":universal-preconditions", ":quantified-preconditions",
    ":conditional-effects", ":probabilistic-effects", ":rewards", ":adl", ":mdp",
    ":action-costs",
})


def read_file(path: str | Path) -> tuple[list[Domain], list[SList], str]:
    """The domains of one file, its problem definitions (still s-expressions: reading them
    needs their domain) and the file's name for error locations."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(str(path), f"cannot read the file ({exc.strerror})") from exc
    w = Where(p.name)
    domains: list[Domain] = []
    problems: list[SList] = []
    for tree in parse_sexprs(text, w.name):
        if not tree or tree[0] != "define" or len(tree) < 2 or not isinstance(tree[1], SList) \
                or not tree[1]:
            raise w.error(tree, "expected '(define (domain NAME) ...)' or "
                          "'(define (problem NAME) ...)'")
        head = tree[1]
        if head[0] == "domain":
            domains.append(_domain(w, tree))
        else:
            problems.append(tree)
    return domains, problems, w.name


def _domain(w: Where, tree: SList) -> Domain:
    head = tree[1]
    if len(head) != 2 or isinstance(head[1], SList):
        raise w.error(head, "expected '(domain NAME)'")
    dom = Domain(name=str(head[1]), path=w.name, line=tree.line)
    for sec in tree[2:]:
        sec = expect_list(w, sec, "a '(:section ...)'", tree.line)
        if not sec or isinstance(sec[0], SList):
            raise w.error(sec, "expected a section keyword such as :action")
        key = sec[0]
        if key == ":requirements":
            for r in sec[1:]:
                if r not in KNOWN_REQUIREMENTS:
                    raise w.error(r, f"requirement {r} is not supported; expected some of "
                                  + " ".join(sorted(KNOWN_REQUIREMENTS)), sec.line)
            dom.requirements = tuple(str(r) for r in sec[1:])
        elif key == ":types":
            for t, parents in typed_list(w, list(sec[1:]), sec.line):
                dom.types[t] = parents
        elif key == ":constants":
            for c, ctypes in typed_list(w, list(sec[1:]), sec.line):
                dom.constants[c] = ctypes
        elif key == ":predicates":
            for p in sec[1:]:
                p = expect_list(w, p, "a predicate '(name ?x ...)'", sec.line)
                pred = name_of(w, p[0] if p else p, "a predicate name", p.line)
                dom.predicates[pred] = len(typed_list(w, list(p[1:]), p.line))
        elif key == ":functions":
            dom.functions = tuple(name_of(w, f[0] if isinstance(f, SList) and f else f,
                                        "a function '(name)'", sec.line)
                                  for f in sec[1:] if not (isinstance(f, Sym) and f == "-"))
        elif key == ":action":
            dom.actions.append(_action(w, sec, dom))
        else:
            raise w.error(sec, f"unknown domain section {key}; expected :requirements, "
                          ":types, :constants, :predicates, :functions or :action")
    _check_types(w, tree, dom)
    return dom


def _check_types(w: Where, tree: SList, dom: Domain) -> None:
    """Every constant and action parameter is of a declared type."""
    for name, types in list(dom.constants.items()) + [(v, t) for a in dom.actions
                                                        for v, t in a.parameters]:
        for t in types:
            if t != "object" and t not in dom.types:
                raise w.error(tree, f"unknown type {t} of {name}")


def _action(w: Where, sec: SList, dom: Domain) -> Action:
    name = name_of(w, sec[1] if len(sec) > 1 else sec, "an action name after :action", sec.line)
    params: Typed = ()
    pre: object = None
    eff: object = None
    i = 2
    while i < len(sec):
        key = sec[i]
        if isinstance(key, SList) or i + 1 >= len(sec):
            raise w.error(key, "expected ':parameters', ':precondition' or ':effect' and a "
                          "value", sec.line)
        val = sec[i + 1]
        if key == ":parameters":
            val = expect_list(w, val, "a parameter list", key.line)
            params = typed_list(w, list(val), val.line)
            for v, _ in params:
                if not v.startswith("?"):
                    raise w.error(val, f"parameter {v} must start with '?'")
        elif key == ":precondition":
            pre = val
        elif key == ":effect":
            eff = val
        else:
            raise w.error(key, f"unknown action key {key}; expected :parameters, "
                          ":precondition or :effect")
        i += 2
    variables = {v for v, _ in params}
    reader = Expressions(w, dom)
    precondition = (reader.formula(pre, variables, sec.line) if pre is not None
                    else And((), sec.line))
    effect = (reader.effect(eff, variables, sec.line) if eff is not None
              else EffectAnd((), sec.line))
    return Action(name, params, precondition, effect, sec.line)


def read_problem(tree: SList, name: str, domain: Domain) -> Problem:
    """A problem definition read against its ``domain``; errors name file ``name`` and line."""
    w = Where(name)
    head = tree[1]
    label = head[1] if head[0] == "problem" and len(head) == 2 else head[0] if len(head) == 1 \
        else None
    if not isinstance(label, Sym):
        raise w.error(head, "expected '(problem NAME)'")
    prob = Problem(name=str(label), path=name, domain="", line=tree.line)
    have_goal = False
    formulas = Expressions(w, domain)
    for sec in tree[2:]:
        sec = expect_list(w, sec, "a '(:section ...)'", tree.line)
        if not sec or isinstance(sec[0], SList):
            raise w.error(sec, "expected a section keyword such as :init")
        key = sec[0]
        if key == ":domain":
            _domain_name(w, sec, domain, prob)
        elif key == ":objects":
            _objects(w, sec, domain, prob)
        elif key == ":init":
            _init(w, sec, formulas, prob)
        elif key == ":goal":
            if len(sec) != 2:
                raise w.error(sec, "expected '(:goal FORMULA)'")
            prob.goal = formulas.formula(sec[1], set(), sec.line)
            have_goal = True
        elif key == ":goal-reward":
            if len(sec) != 2:
                raise w.error(sec, "expected '(:goal-reward NUMBER)'")
            prob.goal_reward = number(w, sec[1], sec.line)
        elif key == ":metric":
            prob.metric = " ".join(_flatten(sec[1:]))
        elif key in (":requirements", ":horizon"):
            continue
        else:
            raise w.error(sec, f"unknown problem section {key}; expected :domain, :objects, "
                          ":init, :goal, :goal-reward or :metric")
    if not have_goal:
        raise w.error(tree, "the problem has no (:goal ...)")
    _check_declared(w, name, domain, prob)
    return prob


def _domain_name(w: Where, sec: SList, domain: Domain, prob: Problem) -> None:
    """A problem's ``(:domain NAME)``: the domain read, by name."""
    if len(sec) != 2:
        raise w.error(sec, "expected '(:domain NAME)'")
    prob.domain = str(sec[1])
    if prob.domain != domain.name:
        raise w.error(sec, f"problem is for domain {prob.domain}, but the domain file "
                      f"defines {domain.name}")


def _objects(w: Where, sec: SList, domain: Domain, prob: Problem) -> None:
    """A problem's ``(:objects ...)``, each of a declared type."""
    for o, types in typed_list(w, list(sec[1:]), sec.line):
        for t in types:
            if t != "object" and t not in domain.types:
                raise w.error(sec, f"unknown type {t} of object {o}")
        prob.objects[o] = types


def _init(w: Where, sec: SList, formulas: Expressions, prob: Problem) -> None:
    """A problem's ``(:init ...)``: its ground atoms (a function's initial value is skipped)."""
    for a in sec[1:]:
        a = expect_list(w, a, "a ground atom", sec.line)
        if a and a[0] == "=":
            continue  # a function's initial value: rewards start at 0 anyway
        atom = formulas.atom(a, set())
        if isinstance(atom, Equal):
            raise w.error(a, "'=' cannot be listed in :init")
        prob.init.add((atom.pred,) + atom.args)


def _check_declared(w: Where, name: str, domain: Domain, prob: Problem) -> None:
    """Every object of the initial state and the goal is declared (or a domain constant)."""
    known = set(prob.objects) | set(domain.constants)
    for fact in prob.init:
        for t in fact[1:]:
            if t not in known:
                raise InputError(name, f"object {t} in {atom_name(fact)} is not declared")
    for t in _terms(prob.goal):
        if not t.startswith("?") and t not in known:
            raise w.error(prob.goal, f"object {t} in the goal is not declared")


def _flatten(items: list) -> list[str]:
    out: list[str] = []
    for x in items:
        out.extend(_flatten(list(x)) if isinstance(x, SList) else [str(x)])
    return out


def _terms(f: Formula) -> list[str]:
    if isinstance(f, Atom):
        return list(f.args)
    if isinstance(f, Equal):
        return [f.left, f.right]
    if isinstance(f, Not):
        return _terms(f.body)
    if isinstance(f, And | Or):
        return [t for y in f.items for t in _terms(y)]
    if isinstance(f, Imply):
        return _terms(f.condition) + _terms(f.consequence)
    return _terms(f.body)


def atom_name(atom: tuple[str, ...]) -> str:
    """("on", "b1", "b2") → "on(b1,b2)"."""
    return f"{atom[0]}({','.join(atom[1:])})"


def read_ppddl(*paths: str | Path) -> tuple[Domain, Problem]:
    """The domain and the problem that one or two files hold (either file may hold both)."""
    domains: list[Domain] = []
    problems: list[tuple[SList, str]] = []
    for path in paths:
        ds, ps, name = read_file(path)
        domains.extend(ds)
        problems.extend((p, name) for p in ps)
    names = ", ".join(str(p) for p in paths)
    if len(domains) != 1:
        where = domains[1].path + f":{domains[1].line}" if len(domains) > 1 else names
        raise InputError(where, f"expected exactly one domain definition in {names}, found "
                         f"{len(domains)}")
    if len(problems) != 1:
        where = f"{problems[1][1]}:{problems[1][0].line}" if len(problems) > 1 else names
        raise InputError(where, f"expected exactly one problem definition in {names}, found "
                         f"{len(problems)}")
    tree, name = problems[0]
    return domains[0], read_problem(tree, name, domains[0])
