"""Search operators and the most specific rule of ExplainExamples."""

from __future__ import annotations

from pbi.learning.data import prepare, vocabulary
from pbi.learning.operators import (
    add_refs,
    change_ranges,
    drop_lits,
    drop_refs,
    literal_pool,
    specific_skeleton,
    split_on_lits,
)
from pbi.learning.score import Skeleton
from pbi.symbols.experience import Experience
from pbi.symbols.literal import Atom, parse_atom, parse_literal
from pbi.symbols.state import State

S = State(("t", "a", "b"), frozenset(parse_literal(f).atom for f in
                                     ["table(t)", "on(a,b)", "on(b,t)"]),
          {Atom("size", ("a",)): 1, Atom("size", ("b",)): 3})
NEXT = State(S.objects, (S.facts - {Atom("on", ("a", "b"))}) | {Atom("inhand", ("a",))}, S.values)
EXAMPLES = prepare([Experience(S, parse_atom("grab(a)"), NEXT)])
VOCAB = vocabulary(EXAMPLES)


def sk(action: str, *context: str) -> Skeleton:
    return Skeleton(parse_atom(action), tuple(parse_literal(c) for c in context))


def test_vocabulary_has_primitive_and_derived_symbols_only_from_data():
    assert VOCAB.predicates == (("above", 2), ("clear", 1), ("inhand", 1), ("inhandNil", 0),
                                ("on", 2), ("table", 1))
    assert VOCAB.functions == (("height", 1), ("size", 1))
    assert VOCAB.function_values["size"] == (1, 3)
    assert VOCAB.function_values["height"] == (0, 1, 2)


def test_most_specific_rule_of_an_example():
    # grab(a): a is X, b (named by the change -on(a,b)) becomes the reference A
    got = specific_skeleton(EXAMPLES[0], VOCAB)
    assert got.action == parse_atom("grab(X)")
    assert set(map(str, got.context)) == {
        "above(X,A)", "clear(X)", "inhandNil()", "on(X,A)", "height(X)=2", "height(A)=1",
        "size(X)=1", "size(A)=3"}


def test_literal_pool_comparisons_skip_trivial_thresholds():
    pool = set(map(str, literal_pool(("X",), VOCAB)))
    assert {"size(X)=1", "size(X)<=1", "size(X)>=3", "clear(X)", "-clear(X)",
            "inhandNil()"} <= pool
    assert "size(X)<=3" not in pool and "size(X)>=1" not in pool
    assert "on(X,X)" not in pool


def test_drop_and_split_and_ranges():
    r = sk("grab(X)", "on(X,A)", "clear(A)", "size(X)<=1")
    assert [str(s) for s in drop_lits(r)] == ["grab(X) : clear(A), size(X)<=1",
                                              "grab(X) : on(X,A), size(X)<=1",
                                              "grab(X) : on(X,A), clear(A)"]
    assert [str(s) for s in drop_refs(r)] == ["grab(X) : size(X)<=1"]
    pairs = [(str(a.context[-1]), str(b.context[-1])) for a, b in split_on_lits(r, VOCAB)]
    assert ("inhand(X)", "-inhand(X)") in pairs and ("size(A)<=1", "size(A)>1") in pairs
    assert ("clear(A)", "-clear(A)") not in pairs
    ranges = {str(s.context[-1]) for s in change_ranges(r, VOCAB)}
    assert {"size(X)=1", "size(X)>=3", "size(X)<=3", "size(X)!=1"} <= ranges
    assert "size(X)<=1" not in ranges


def test_add_refs_relates_a_fresh_variable():
    added = {str(s.context[-1]) for s in add_refs(sk("grab(X)", "clear(X)"), VOCAB)}
    assert {"on(X,A)", "on(A,X)", "table(A)", "above(A,X)"} <= added
