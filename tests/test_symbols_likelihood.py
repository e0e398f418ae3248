"""The rule-set likelihood against hand-computed values (docs/formats.md, semantics 1–4)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from pbi.symbols.experience import Experience, read_experiences
from pbi.symbols.likelihood import (
    covering_bindings,
    covering_rule,
    mean_log_likelihood,
    transition_probability,
)
from pbi.symbols.literal import Atom, parse_atom, parse_literal
from pbi.symbols.rules import Rule, RuleSet, load_rules
from pbi.symbols.state import State, load_state

FORMATS = Path(__file__).resolve().parent / "data" / "formats"  # example files of docs/formats.md

P_MIN = 1e-10


def state(objects: str, facts: str, values: dict[str, int] | None = None) -> State:
    return State.from_json({"objects": objects.split(), "facts": facts.split(),
                            "values": values or {}})


def rule(action: str, context: list[str], outcomes: list[tuple[float, list[str]]],
         p_noise: float) -> Rule:
    return Rule.from_json({"action": action, "context": context,
                           "outcomes": [{"p": p, "changes": c} for p, c in outcomes],
                           "p_noise": p_noise})


def ruleset(*rules: Rule, default: float = 0.2) -> RuleSet:
    return RuleSet(tuple(rules), default, P_MIN)


# Three blocks on a table; c is on b.
S = state("t a b c", "table(t) block(a) block(b) block(c) on(a,t) on(b,t) on(c,b)",
          {"size(a)": 1, "size(b)": 2, "size(c)": 3})
GRAB = rule("grab(X)", ["on(X,Y)", "clear(X)"],
            [(0.7, ["inhand(X)", "-on(X,Y)"]), (0.2, [])], 0.1)


def grabbed(s: State, x: str, y: str) -> State:
    return State(s.objects, (s.facts - {Atom("on", (x, y))}) | {Atom("inhand", (x,))}, s.values)


def test_derived_symbols_are_computed():
    assert S.holds(parse_literal("clear(c)")) and not S.holds(parse_literal("clear(b)"))
    assert S.holds(parse_literal("above(c,t)")) and not S.holds(parse_literal("above(t,c)"))
    assert S.holds(parse_literal("inhandNil()"))
    assert S.value(Atom("height", ("c",))) == 2 and S.value(Atom("height", ("t",))) == 0
    assert S.holds(parse_literal("height(c)>=2")) and not S.holds(parse_literal("size(t)<9"))


def test_unique_deictic_reference_covers_with_outcome_sum():
    rs = ruleset(GRAB)
    exp = Experience(S, parse_atom("grab(a)"), grabbed(S, "a", "t"))
    assert covering_rule(rs, S, parse_atom("grab(a)")) == (GRAB, {"X": "a", "Y": "t"})
    assert transition_probability(rs, exp) == pytest.approx(0.7 + 0.1 * P_MIN, rel=1e-12)
    # the empty outcome explains "no change"
    same = Experience(S, parse_atom("grab(a)"), S)
    assert transition_probability(rs, same) == pytest.approx(0.2 + 0.1 * P_MIN, rel=1e-12)
    # an unexplained successor has only the noise likelihood
    odd = Experience(S, parse_atom("grab(a)"), grabbed(S, "b", "t"))
    assert transition_probability(rs, odd) == pytest.approx(0.1 * P_MIN, rel=1e-12)


def test_context_failure_falls_back_to_default():
    rs = ruleset(GRAB, default=0.2)
    # b is not clear: the rule does not cover; the default explains no change with 1 - 0.2
    assert covering_rule(rs, S, parse_atom("grab(b)")) is None
    assert transition_probability(rs, Experience(S, parse_atom("grab(b)"), S)) == \
        pytest.approx(0.8)
    moved = grabbed(S, "b", "t")
    assert transition_probability(rs, Experience(S, parse_atom("grab(b)"), moved)) == \
        pytest.approx(0.2 * P_MIN)


def test_ambiguous_deictic_reference_falls_back_to_default():
    # push(X) with a deictic Y that must be any clear block other than X: a and c qualify when
    # X = b, so the reference is ambiguous and the default rule applies.
    push = rule("push(X)", ["block(Y)", "clear(Y)"], [(0.9, ["out(Y)"])], 0.1)
    rs = ruleset(push, default=0.3)
    assert len(covering_bindings(push, S, parse_atom("push(b)"))) == 2
    assert covering_rule(rs, S, parse_atom("push(b)")) is None
    out_a = State(S.objects, S.facts | {Atom("out", ("a",))}, S.values)
    assert transition_probability(rs, Experience(S, parse_atom("push(b)"), out_a)) == \
        pytest.approx(0.3 * P_MIN)
    assert transition_probability(rs, Experience(S, parse_atom("push(b)"), S)) == \
        pytest.approx(0.7)
    # X = a: Y ≠ X leaves only c, a unique binding, so the rule covers
    out_c = State(S.objects, S.facts | {Atom("out", ("c",))}, S.values)
    assert covering_bindings(push, S, parse_atom("push(a)")) == [{"X": "a", "Y": "c"}]
    assert transition_probability(rs, Experience(S, parse_atom("push(a)"), out_c)) == \
        pytest.approx(0.9 + 0.1 * P_MIN)


def test_function_comparison_in_context():
    small = rule("grab(X)", ["clear(X)", "size(X)<2"], [(0.6, ["inhand(X)"])], 0.4)
    big = rule("grab(X)", ["clear(X)", "size(X)>=2"], [(0.1, ["inhand(X)"]), (0.85, [])], 0.05)
    rs = ruleset(small, big)
    held = lambda x: State(S.objects, S.facts | {Atom("inhand", (x,))}, S.values)  # noqa: E731
    # a has size 1 → small; c has size 3 → big
    assert transition_probability(rs, Experience(S, parse_atom("grab(a)"), held("a"))) == \
        pytest.approx(0.6 + 0.4 * P_MIN)
    assert transition_probability(rs, Experience(S, parse_atom("grab(c)"), held("c"))) == \
        pytest.approx(0.1 + 0.05 * P_MIN)
    assert transition_probability(rs, Experience(S, parse_atom("grab(c)"), S)) == \
        pytest.approx(0.85 + 0.05 * P_MIN)


def test_two_covering_rules_fall_back_to_default():
    r1 = rule("grab(X)", ["clear(X)"], [(1.0, ["inhand(X)"])], 0.0)
    r2 = rule("grab(X)", ["block(X)"], [(1.0, ["inhand(X)"])], 0.0)
    rs = ruleset(r1, r2, default=0.25)
    held = State(S.objects, S.facts | {Atom("inhand", ("a",))}, S.values)
    assert covering_rule(rs, S, parse_atom("grab(a)")) is None
    assert transition_probability(rs, Experience(S, parse_atom("grab(a)"), held)) == \
        pytest.approx(0.25 * P_MIN)
    # b is not clear, so only r2 covers grab(b)
    held_b = State(S.objects, S.facts | {Atom("inhand", ("b",))}, S.values)
    assert transition_probability(rs, Experience(S, parse_atom("grab(b)"), held_b)) == 1.0


def test_outcomes_with_the_same_effect_add_up_and_redundant_changes_are_no_ops():
    # on(a,t) already holds: the first outcome changes nothing, like the second
    r = rule("tap(X)", ["on(X,Y)"], [(0.3, ["on(X,Y)"]), (0.5, []), (0.15, ["out(X)"])], 0.05)
    rs = ruleset(r)
    assert transition_probability(rs, Experience(S, parse_atom("tap(a)"), S)) == \
        pytest.approx(0.8 + 0.05 * P_MIN)


def test_variables_bind_distinct_objects_and_actions_unify():
    r = rule("stack(X,Y)", ["on(X,Z)"], [(1.0, [])], 0.0)
    assert covering_bindings(r, S, parse_atom("stack(a,a)")) == []
    assert covering_bindings(r, S, parse_atom("stack(c,a)")) == [{"X": "c", "Y": "a", "Z": "b"}]
    # Z may not be Y: c is on b, so with Y = b no binding remains
    assert covering_bindings(r, S, parse_atom("stack(c,b)")) == []
    assert covering_bindings(r, S, parse_atom("grab(c)")) == []
    assert covering_bindings(r, S, parse_atom("stack(c)")) == []


def test_negated_deictic_context():
    # Y: a block not on the table — only c
    r = rule("look(X)", ["block(Y)", "-on(Y,X)"], [(1.0, [])], 0.0)
    assert covering_bindings(r, S, parse_atom("look(t)")) == [{"X": "t", "Y": "c"}]


def test_examples_evaluate_by_hand():
    rs = load_rules(FORMATS / "rules_blocks.json")
    exps = list(read_experiences(FORMATS / "experiences_blocks.jsonl"))
    s0 = load_state(FORMATS / "state_paper.json")
    assert exps[0].state == s0
    assert len(rs.rules) == 3 and rs.p_min == 1e-10 and rs.default_p_noise == 0.1
    # 1. grab(r1), taken and tipped over: rule 1, first outcome, plus its noise share;
    # 2. puton(r2), r1 slips onto the table: rule 2 (T binds to t), second outcome;
    # 3. grab(r3), nothing happens: rule 1, the outcome without changes;
    # 4. puton(g1) with an empty hand: no rule covers, nothing changes: default 1 - 0.1;
    # 5. grab(r3), r3 falls off the table: no outcome of rule 1 gives it, only its noise.
    expected = [0.85 + 0.05e-10, 0.15 + 0.1e-10, 0.1 + 0.05e-10, 1 - 0.1, 0.05e-10]
    probs = [transition_probability(rs, e) for e in exps]
    assert probs == pytest.approx(expected, rel=1e-12)
    assert mean_log_likelihood(rs, exps) == pytest.approx(
        sum(math.log(p) for p in expected) / 5, rel=1e-12)
    rule, binding = covering_rule(rs, exps[1].state, exps[1].action)
    assert rule is rs.rules[1] and binding == {"X": "r2", "Y": "r1", "T": "t"}
    assert covering_rule(rs, exps[3].state, exps[3].action) is None


def test_mean_log_likelihood_of_impossible_transition_is_minus_infinity():
    rs = RuleSet((), 0.0, P_MIN)
    moved = grabbed(S, "a", "t")
    assert mean_log_likelihood(rs, [Experience(S, parse_atom("grab(a)"), moved)]) == -math.inf
    with pytest.raises(ValueError):
        mean_log_likelihood(rs, [])
