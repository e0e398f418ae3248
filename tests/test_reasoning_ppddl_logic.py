"""Property tests of the PPDDL reader (random conditions written out and read back) and of the
disjoint cubes of ground conditions (checked on every assignment)."""

import itertools

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pbi.errors import InputError
from pbi.reasoning.ppddl import load_ppddl, read_ppddl
from pbi.reasoning.ppddl.logic import FALSE, TRUE, cubes, negation
from pbi.reasoning.ppddl.syntax import And, Atom, Equal, Imply, Not, Or, Quantified

# ---- random conditions over a fixed domain ---------------------------------------------------
VARS = ("?x", "?y")


def atoms(bound):
    terms = st.sampled_from(["a", "b", *bound])
    return st.one_of(
        st.builds(lambda t: ("p", t), terms),
        st.just(("q",)),
        st.builds(lambda t, u: ("r", t, u), terms, terms),
        st.builds(lambda t, u: ("=", t, u), terms, terms))


def formulas(bound=("?x",), depth=3):
    if depth == 0:
        return atoms(bound)
    sub = formulas(bound, depth - 1)
    inner = formulas(bound + ("?y",), depth - 1) if "?y" not in bound else sub
    return st.one_of(
        atoms(bound),
        st.builds(lambda f: ("not", f), sub),
        st.builds(lambda fs: ("and", *fs), st.lists(sub, max_size=3)),
        st.builds(lambda fs: ("or", *fs), st.lists(sub, min_size=1, max_size=3)),
        st.builds(lambda f, g: ("imply", f, g), sub, sub),
        st.builds(lambda q, f: (q, "?y", f), st.sampled_from(["exists", "forall"]), inner))


def render(f) -> str:
    head = f[0]
    if head in ("exists", "forall"):
        return f"({head} ({f[1]} - obj) {render(f[2])})"
    if head in ("not", "and", "or", "imply"):
        return "(" + " ".join([head] + [render(x) for x in f[1:]]) + ")"
    return "(" + " ".join(f) + ")"


def same(f, node) -> bool:
    head = f[0]
    if head in ("exists", "forall"):
        return isinstance(node, Quantified) and node.universal == (head == "forall") \
            and node.variables == ((f[1], ("obj",)),) and same(f[2], node.body)
    if head == "not":
        return isinstance(node, Not) and same(f[1], node.body)
    if head in ("and", "or"):
        cls = And if head == "and" else Or
        return isinstance(node, cls) and len(node.items) == len(f) - 1 and all(
            same(x, y) for x, y in zip(f[1:], node.items, strict=True))
    if head == "imply":
        return isinstance(node, Imply) and same(f[1], node.condition) and \
            same(f[2], node.consequence)
    if head == "=":
        return isinstance(node, Equal) and (node.left, node.right) == f[1:]
    return isinstance(node, Atom) and node.pred == head and node.args == f[1:]


DOMAIN = """(define (domain d)
  (:requirements :adl)
  (:types obj)
  (:predicates (p ?o - obj) (q) (r ?o ?u - obj))
  (:action act :parameters (?x - obj)
    :precondition {pre}
    :effect (q)))
(define (problem pr) (:domain d) (:objects a b - obj) (:init (p a)) (:goal (q)))
"""


@settings(max_examples=60, deadline=None)
@given(formulas())
def test_conditions_read_back_as_written(tmp_path_factory, f):
    path = tmp_path_factory.mktemp("ppddl") / "d.pddl"
    path.write_text(DOMAIN.format(pre=render(f)))
    domain, _ = read_ppddl(path)
    assert same(f, domain.actions[0].precondition)


@settings(max_examples=40, deadline=None)
@given(formulas(), st.integers(0, 10_000))
def test_a_damaged_condition_is_reported_with_its_line(tmp_path_factory, f, cut):
    text = DOMAIN.format(pre=render(f))
    start = text.index(":precondition")
    k = start + cut % (text.index(":effect") - start)
    damaged = text[:k] + "\n(" + text[k:]  # one more '(' somewhere in the precondition
    path = tmp_path_factory.mktemp("ppddl") / "d.pddl"
    path.write_text(damaged)
    with pytest.raises(InputError, match=r"d\.pddl:\d+: "):
        load_ppddl(path)


# ---- disjoint cubes --------------------------------------------------------------------------
N_ATOMS = 4


def ground_formulas(depth=3):
    lit = st.builds(lambda i, v: ("lit", i, v), st.integers(0, N_ATOMS - 1), st.booleans())
    if depth == 0:
        return st.one_of(lit, st.just(TRUE), st.just(FALSE))
    sub = ground_formulas(depth - 1)
    return st.one_of(lit, st.builds(lambda fs: ("and", tuple(fs)), st.lists(sub, min_size=2,
                                                                              max_size=3)),
                     st.builds(lambda fs: ("or", tuple(fs)), st.lists(sub, min_size=2,
                                                                            max_size=3)))


def holds(f, state) -> bool:
    if f == TRUE:
        return True
    if f == FALSE:
        return False
    if f[0] == "lit":
        return state[f[1]] == f[2]
    parts = [holds(x, state) for x in f[1]]
    return all(parts) if f[0] == "and" else any(parts)


@settings(max_examples=80, deadline=None)
@given(ground_formulas())
def test_cubes_are_disjoint_and_cover_the_formula(f):
    cs = cubes(f)
    for state in itertools.product([False, True], repeat=N_ATOMS):
        inside = [all(state[i] for i in p) and not any(state[i] for i in n) for p, n in cs]
        assert sum(inside) == int(holds(f, state))
        assert holds(negation(f), state) != holds(f, state)
