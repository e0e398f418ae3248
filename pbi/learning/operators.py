"""Search operators over rule skeletons (Pasula, Zettlemoyer and Kaelbling 2007, §5.2).

Each operator maps a rule skeleton (action and context) to variants; the search in
:mod:`pbi.learning.search` turns them into candidate rule sets and keeps the best.

- ExplainExamples: the most specific rule for an example (action arguments lifted to variables,
  one deictic reference per further object named by the example's changes, the context every
  positive literal and function value that holds over these objects), then trimmed by dropping
  literals while that helps.
- DropLits / AddLits: remove a context literal / add a literal or its negation over the rule's
  variables (predicates and function comparisons from the data's vocabulary).
- DropRefs / AddRefs: remove a deictic reference with every literal naming it / introduce a new
  reference through one literal relating it to the rule's variables.
- SplitOnLits: replace a rule by two, one with a literal and one with its negation (for function
  comparisons: f ≤ t and f > t).
- ChangeRanges: generalise or move a comparison (change its operator or its threshold).
- MergeRules: replace two rules by the literals their contexts share.
Nothing here knows a domain's predicate names; the vocabulary comes from the data.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator

from pbi.learning.data import Example, Vocabulary
from pbi.learning.score import Skeleton
from pbi.symbols.literal import Atom, Comparison, Literal

ARG_NAMES = ("X", "Y", "Z", "W")
REF_NAMES = ("A", "B", "C", "D", "E", "F", "G", "H")
MAX_THRESHOLDS = 6


def argument_variables(n: int) -> tuple[str, ...]:
    return tuple(ARG_NAMES[i] if i < len(ARG_NAMES) else f"X{i}" for i in range(n))


def fresh_variable(used: set[str]) -> str:
    for name in REF_NAMES:
        if name not in used:
            return name
    i = 1
    while f"R{i}" in used:
        i += 1
    return f"R{i}"


def thresholds(vocab: Vocabulary, name: str) -> tuple[int, ...]:
    vals = vocab.function_values.get(name, ())
    if len(vals) <= MAX_THRESHOLDS:
        return vals
    idx = sorted({round(k * (len(vals) - 1) / (MAX_THRESHOLDS - 1)) for k in
                  range(MAX_THRESHOLDS)})
    return tuple(vals[i] for i in idx)


def literal_pool(variables: tuple[str, ...], vocab: Vocabulary) -> list[Literal | Comparison]:
    """Every literal (both signs) and function comparison over distinct ``variables``."""
    out: list[Literal | Comparison] = []
    for name, k in vocab.predicates:
        for args in itertools.permutations(variables, k):
            atom = Atom(name, args)
            out.append(Literal(atom, True))
            out.append(Literal(atom, False))
    for name, k in vocab.functions:
        vals = thresholds(vocab, name)
        if len(vals) < 2:
            continue
        for args in itertools.permutations(variables, k):
            term = Atom(name, args)
            for v in vals:
                out.append(Comparison(term, "=", v))
                if v != vals[-1]:
                    out.append(Comparison(term, "<=", v))
                if v != vals[0]:
                    out.append(Comparison(term, ">=", v))
    return out


def _contradicts(lit: Literal | Comparison, context: tuple) -> bool:
    if lit in context:
        return True
    return isinstance(lit, Literal) and lit.negated() in context


def drop_lits(sk: Skeleton) -> Iterator[Skeleton]:
    for i in range(len(sk.context)):
        yield Skeleton(sk.action, sk.context[:i] + sk.context[i + 1:])


def add_lits(sk: Skeleton, vocab: Vocabulary) -> Iterator[Skeleton]:
    for lit in literal_pool(sk.variables(), vocab):
        if not _contradicts(lit, sk.context):
            yield Skeleton(sk.action, sk.context + (lit,))


def drop_refs(sk: Skeleton) -> Iterator[Skeleton]:
    args = set(sk.action.args)
    for v in sk.variables():
        if v in args:
            continue
        yield Skeleton(sk.action, tuple(c for c in sk.context if v not in c.variables()))


def add_refs(sk: Skeleton, vocab: Vocabulary) -> Iterator[Skeleton]:
    variables = sk.variables()
    new = fresh_variable(set(variables))
    for name, k in vocab.predicates:
        if k == 1:
            yield Skeleton(sk.action, sk.context + (Literal(Atom(name, (new,))),))
        elif k == 2:
            for v in variables:
                yield Skeleton(sk.action, sk.context + (Literal(Atom(name, (v, new))),))
                yield Skeleton(sk.action, sk.context + (Literal(Atom(name, (new, v))),))


def split_on_lits(sk: Skeleton, vocab: Vocabulary) -> Iterator[tuple[Skeleton, Skeleton]]:
    for lit in literal_pool(sk.variables(), vocab):
        if isinstance(lit, Literal):
            if not lit.positive or _contradicts(lit, sk.context):
                continue
            other: Literal | Comparison = lit.negated()
        else:
            if lit.op != "<=":
                continue
            other = Comparison(lit.term, ">", lit.value)
        yield (Skeleton(sk.action, sk.context + (lit,)), Skeleton(sk.action, sk.context + (other,)))


def change_ranges(sk: Skeleton, vocab: Vocabulary) -> Iterator[Skeleton]:
    for i, c in enumerate(sk.context):
        if not isinstance(c, Comparison):
            continue
        for op in ("=", "!=", "<=", ">="):
            for v in thresholds(vocab, c.term.name):
                new = Comparison(c.term, op, v)
                if new != c:
                    yield Skeleton(sk.action, sk.context[:i] + (new,) + sk.context[i + 1:])


def merge_rules(a: Skeleton, b: Skeleton) -> Skeleton | None:
    """The common generalisation of two rules of one action: the literals both contexts share
    (undoes a split whose parts turned out alike)."""
    if a.action != b.action:
        return None
    shared = set(b.context)
    ctx = tuple(c for c in a.context if c in shared)
    if len(ctx) == len(a.context) or len(ctx) == len(b.context):
        return None
    return Skeleton(a.action, ctx)


def specific_skeleton(ex: Example, vocab: Vocabulary) -> Skeleton:
    """ExplainExamples' most specific rule for ``ex`` (before trimming)."""
    action = ex.exp.action
    args = argument_variables(len(action.args))
    binding = dict(zip(args, action.args, strict=True))
    objects = list(action.args)
    for a in sorted(ex.added | ex.removed, key=str):
        for o in a.args:
            if o not in objects:
                objects.append(o)
                binding[fresh_variable(set(binding))] = o
    inverse = {o: v for v, o in binding.items()}
    state = ex.exp.state
    context: list[Literal | Comparison] = []
    variables = tuple(binding)
    for name, k in vocab.predicates:
        for vs in itertools.permutations(variables, k):
            atom = Atom(name, tuple(binding[v] for v in vs))
            if state.holds(Literal(atom)):
                context.append(Literal(Atom(name, vs)))
    for term, value in sorted(state.all_values.items(), key=lambda kv: str(kv[0])):
        if term.args and all(o in inverse for o in term.args) and \
                len(vocab.function_values.get(term.name, ())) >= 2:
            context.append(Comparison(Atom(term.name, tuple(inverse[o] for o in term.args)), "=",
                                      value))
    return Skeleton(Atom(action.name, args), tuple(context))
