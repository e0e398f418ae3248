"""Ground conditions: quantifiers expanded, static atoms decided, and disjoint cubes.

A condition of the typed syntax is grounded under a binding of its free variables: ``forall``
becomes the conjunction and ``exists`` the disjunction of its body over the objects of the
variables' types, ``(imply a b)`` becomes ``(or (not a) b)``, negations are pushed down to the
atoms (negation normal form), and atoms of static predicates and equalities are replaced by
their truth in ``:init``. What remains is a formula over dynamic ground atoms (indices):
:data:`TRUE`, :data:`FALSE`, ``("lit", atom, positive)``, ``("and", items)`` or ``("or", items)``.

:func:`cubes` turns such a formula into a list of *cubes* (conjunctions of literals, as
(positive atoms, negative atoms)) that are pairwise disjoint — no state satisfies two of them —
and whose union is the formula. Disjointness matters because a ground rule's context is a
cube, and the cases of one action must exclude each other (an ``exclusive`` model). First the
disjunctive normal form (the product of the conjuncts' cubes, contradictory cubes dropped),
then each cube c_k is made disjoint from the earlier c_1..c_{k-1} by splitting off, for each
earlier cube d that it can meet, the cases "first literal of d (not in c_k) false", "that one
true and the next false", and so on (a disjoint sum of products). The negation of a cube
l_1 ∧ … ∧ l_m gives the cubes ¬l_1, l_1 ∧ ¬l_2, …: the partition of a ``when`` condition's
false case.
"""

from __future__ import annotations

from collections.abc import Callable

from pbi.errors import InputError
from pbi.reasoning.ppddl.syntax import And, Atom, Equal, Formula, Imply, Not, Or, Quantified

TRUE = ("true",)
FALSE = ("false",)
MAX_CUBES = 4096

GroundFormula = tuple
Cube = tuple[frozenset[int], frozenset[int]]  # (atoms that hold, atoms that do not)


class Context:
    """What grounding a condition needs: the objects of a type, whether a ground atom is static
    and its truth, and the index of a dynamic ground atom."""

    def __init__(self, objects_of: Callable[[tuple[str, ...]], list[str]],
                 is_static: Callable[[tuple[str, ...]], bool],
                 static_truth: Callable[[tuple[str, ...]], bool],
                 atom: Callable[[tuple[str, ...]], int], path: str) -> None:
        self.objects_of = objects_of
        self.is_static = is_static
        self.static_truth = static_truth
        self.atom = atom
        self.path = path


def _and(items: list[GroundFormula]) -> GroundFormula:
    out: list[GroundFormula] = []
    for x in items:
        if x == FALSE:
            return FALSE
        if x == TRUE:
            continue
        out.extend(x[1] if x[0] == "and" else [x])
    return TRUE if not out else out[0] if len(out) == 1 else ("and", tuple(out))


def _or(items: list[GroundFormula]) -> GroundFormula:
    out: list[GroundFormula] = []
    for x in items:
        if x == TRUE:
            return TRUE
        if x == FALSE:
            continue
        out.extend(x[1] if x[0] == "or" else [x])
    return FALSE if not out else out[0] if len(out) == 1 else ("or", tuple(out))


def ground(f: Formula, binding: dict[str, str], ctx: Context,
           positive: bool = True) -> GroundFormula:
    """``f`` (or its negation, with ``positive`` False) grounded in negation normal form."""
    if isinstance(f, Atom):
        a = f.ground(binding)
        if ctx.is_static(a):
            return TRUE if ctx.static_truth(a) == positive else FALSE
        return ("lit", ctx.atom(a), positive)
    if isinstance(f, Equal):
        same = binding.get(f.left, f.left) == binding.get(f.right, f.right)
        return TRUE if same == positive else FALSE
    if isinstance(f, Not):
        return ground(f.body, binding, ctx, not positive)
    if isinstance(f, And | Or):
        conjunctive = isinstance(f, And) == positive
        parts = []
        for y in f.items:
            g = ground(y, binding, ctx, positive)
            if g == (FALSE if conjunctive else TRUE):
                return g  # decided: the remaining parts are not grounded (nor their atoms)
            parts.append(g)
        return _and(parts) if conjunctive else _or(parts)
    if isinstance(f, Imply):
        parts = [ground(f.condition, binding, ctx, False),
                 ground(f.consequence, binding, ctx, True)]
        return _or(parts) if positive else _and([ground(f.condition, binding, ctx, True),
                                                 ground(f.consequence, binding, ctx, False)])
    if isinstance(f, Quantified):
        parts = [ground(f.body, b, ctx, positive) for b in expand(f.variables, binding, ctx)]
        return _and(parts) if f.universal == positive else _or(parts)
    raise TypeError(f"not a formula: {f!r}")


def expand(variables: tuple[tuple[str, tuple[str, ...]], ...], binding: dict[str, str],
           ctx: Context) -> list[dict[str, str]]:
    """Every extension of ``binding`` to the quantified ``variables``."""
    out = [dict(binding)]
    for v, types in variables:
        objs = ctx.objects_of(types)
        out = [dict(b, **{v: o}) for b in out for o in objs]
    return out


def _dnf(f: GroundFormula, where: str) -> list[Cube]:
    if f == TRUE:
        return [(frozenset(), frozenset())]
    if f == FALSE:
        return []
    if f[0] == "lit":
        return [(frozenset([f[1]]), frozenset())] if f[2] else [(frozenset(), frozenset([f[1]]))]
    if f[0] == "or":
        out: list[Cube] = []
        for y in f[1]:
            out.extend(_dnf(y, where))
        return out
    acc: list[Cube] = [(frozenset(), frozenset())]
    for y in f[1]:
        nxt = []
        for p1, n1 in acc:
            for p2, n2 in _dnf(y, where):
                p, n = p1 | p2, n1 | n2
                if not p & n:
                    nxt.append((p, n))
        acc = nxt
        if len(acc) > MAX_CUBES:
            raise InputError(where, f"the condition has more than {MAX_CUBES} cases")
    return acc


def _subtract(c: Cube, d: Cube) -> list[Cube]:
    """Disjoint cubes covering c ∧ ¬d."""
    if c[0] & d[1] or c[1] & d[0]:
        return [c]
    lits = [(True, i) for i in sorted(d[0] - c[0])] + [(False, i) for i in sorted(d[1] - c[1])]
    out = []
    pos, neg = set(c[0]), set(c[1])
    for positive, i in lits:
        if positive:
            out.append((frozenset(pos), frozenset(neg | {i})))
            pos.add(i)
        else:
            out.append((frozenset(pos | {i}), frozenset(neg)))
            neg.add(i)
    return out


def cubes(f: GroundFormula, where: str = "") -> list[Cube]:
    """Pairwise disjoint cubes whose union is ``f`` (see the module docstring); ``where``
    names the condition in an error."""
    terms = []
    for c in _dnf(f, where):
        if c not in terms:
            terms.append(c)
    # drop cubes implied by a more general one
    terms = [c for c in terms if not any(d != c and d[0] <= c[0] and d[1] <= c[1]
                                         for d in terms)]
    out: list[Cube] = []
    for k, c in enumerate(terms):
        pieces = [c]
        for d in terms[:k]:
            pieces = [q for p in pieces for q in _subtract(p, d)]
        out.extend(pieces)
        if len(out) > MAX_CUBES:
            raise InputError(where, f"the condition has more than {MAX_CUBES} cases")
    return out


def negation(f: GroundFormula) -> GroundFormula:
    """¬f in negation normal form."""
    if f == TRUE:
        return FALSE
    if f == FALSE:
        return TRUE
    if f[0] == "lit":
        return ("lit", f[1], not f[2])
    parts = [negation(y) for y in f[1]]
    return _or(parts) if f[0] == "and" else _and(parts)
