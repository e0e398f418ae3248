"""Grounding NID rules: the ground model's exact semantics equal the rules format's likelihood."""

import json
from pathlib import Path

import numpy as np
import pytest

from pbi.reasoning.ground import GroundModel, GroundOutcome, GroundRule, relaxed_reachable_rules
from pbi.reasoning.grounding import ground_rules
from pbi.reasoning.simulator import random_blocks_state, sample_transition
from pbi.symbols.experience import Experience
from pbi.symbols.likelihood import covering_rule, transition_probability
from pbi.symbols.literal import parse_atom
from pbi.symbols.rules import RuleSet, load_rules
from pbi.symbols.state import State, load_state

DATA = Path(__file__).parent / "data" / "reasoning"


@pytest.fixture(scope="module")
def example():
    return load_rules(DATA / "rules_upright.json"), load_state(DATA / "state_paper.json")


def states_along_random_runs(rules, n_states, seed):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n_states:
        s = random_blocks_state(int(rng.integers(3, 6)), rng)
        for _ in range(6):
            out.append(s)
            model, _ = ground_rules(rules, s)
            if not model.actions:
                break
            a = model.actions[int(rng.integers(len(model.actions)))]
            s = sample_transition(rules, s, parse_atom(a), rng)
    return out


def test_covering_matches_the_rules_semantics(example):
    rules, paper = example
    for s in [paper] + states_along_random_runs(rules, 30, 1):
        model, bits = ground_rules(rules, s)
        for k, a in enumerate(model.actions):
            r = model.covering(bits, k)
            cover = covering_rule(rules, s, parse_atom(a))
            assert (r is None) == (cover is None), (a, s.to_json())
            if cover is not None:
                assert model.rules[r].group == rules.rules.index(cover[0])


def test_outcomes_match_the_likelihood(example):
    rules, paper = example
    for s in [paper] + states_along_random_runs(rules, 20, 2):
        model, bits = ground_rules(rules, s)
        for k, a in enumerate(model.actions):
            r = model.covering(bits, k)
            if r is None:
                continue
            noise = model.rules[r].p_noise
            for p, nxt in model.outcomes(bits, k):
                facts = {parse_atom(x) for x in model.decode(nxt)}
                static = {f for f in s.facts if model.atom_index(str(f)) is None}
                s2 = State(s.objects, frozenset(facts | static), s.values)
                exp = Experience(s, parse_atom(a), s2)
                expected = transition_probability(rules, exp) - noise * rules.p_min
                if s2.facts == s.facts:
                    expected += noise  # planning counts the noise outcome as no change
                assert p == pytest.approx(expected)


def test_static_literals_prune_ground_rules(example):
    rules, paper = example
    model, _ = ground_rules(rules, paper)
    # block(X) and table(X) are static: nobody grabs the table, puton(t) uses the table rule
    assert "grab(t)" not in model.actions
    for r in model.rules:
        action = model.actions[r.action]
        if action == "puton(t)":
            assert r.group == 2
        else:
            assert r.group in (0, 1)
    # the contexts hold no static literal any more
    names = {model.literal_name(i) for r in model.rules for i in r.pos + r.neg}
    assert not any(n.startswith(("block(", "table(")) for n in names)


def test_deictic_reference_with_two_bindings_does_not_cover():
    rules = RuleSet.from_json(json.loads("""{"format": "pbi-rules/1", "p_min": 1e-10,
      "default": {"p_noise": 0.0},
      "rules": [{"action": "lift(X)", "context": ["near(X,Y)"],
                 "outcomes": [{"p": 1.0, "changes": ["up(X)"]}], "p_noise": 0.0}]}"""))
    one = State.from_json({"objects": ["a", "b", "c"], "facts": ["near(a,b)"]})
    two = State.from_json({"objects": ["a", "b", "c"], "facts": ["near(a,b)", "near(a,c)"]})
    m1, b1 = ground_rules(rules, one)
    m2, b2 = ground_rules(rules, two)
    assert m1.covering(b1, m1.action_index("lift(a)")) is not None
    assert m2.covering(b2, m2.action_index("lift(a)")) is None


def test_relaxed_reachability_by_hand():
    # atoms 0, 1, 2; rule 0 needs 0 and adds 1; rule 1 needs 1 and adds 2; rule 2 needs 2 false
    # and 0 false: 0 is never deleted, so rule 2 can never hold
    rules = [((0,), (), (GroundOutcome(1.0, (1,), ()),)),
             ((1,), (), (GroundOutcome(1.0, (2,), ()),)),
             ((), (0, 2), (GroundOutcome(1.0, (), ()),))]
    assert relaxed_reachable_rules(3, rules, initial=0b001) == [True, True, False]


def test_derived_none_literal_exact():
    m = GroundModel(objects=("a", "b"), atoms=("on(a,b)", "on(b,a)"),
                    derived=(), actions=("x",),
                    rules=(GroundRule(0, (), (0,), (GroundOutcome(1.0, (0,), ()),), 0.0, 0),))
    assert m.covering(0b00, 0) == 0
    assert m.covering(0b01, 0) is None
    assert m.outcomes(0b00, 0) == [(1.0, 0b01)]


def test_a_model_without_actions_has_no_rule_for_them_and_no_planner_takes_them(example):
    """GroundModel.without: the excluded actions keep their place but no rule covers them, the
    others keep theirs. From the paper's scene every planner plans without puton(r2) (the
    reds' tower then starts from another red) and without grab(r1) when that leaves no
    way to the goal: LRTDP, which searches for one, finds none; PRADA moves r3 instead."""
    from pbi.reasoning.goals import goal_from_json
    from pbi.reasoning.registry import default_settings, make_planner, plan_state, planner_names
    rules, state = example
    model, bits = ground_rules(rules, state)
    out = model.without(["grab(r1)", "grab(nothing)"])
    r1 = model.action_index("grab(r1)")
    assert out.actions == model.actions and out.atoms == model.atoms
    assert out.rules_of(r1) == () and model.rules_of(r1)
    assert r1 not in out.applicable(bits) and r1 in model.applicable(bits)
    assert [model.actions[a] for a in out.applicable(bits)] == \
        [model.actions[a] for a in model.applicable(bits) if a != r1]
    assert model.without([]) is model
    goal = goal_from_json({"builtin": "clearance"}, "goal")
    for name in planner_names():
        def planner(name=name):
            return make_planner(name, default_settings(name, time_limit_s=None, samples=200),
                                seed=1)
        decision = plan_state(planner(), rules, goal, state, exclude=["puton(r2)"])
        assert decision.action in ("grab(r1)", "grab(r3)"), name
        assert "puton(r2)" not in decision.plan, name
        stuck = plan_state(planner(), rules, goal, state, exclude=["grab(r1)"])
        assert "grab(r1)" not in stuck.plan, name
    assert plan_state(make_planner("lrtdp"), rules, goal, state, ["grab(r1)"]).action is None
    assert plan_state(make_planner("prada"), rules, goal, state, ["grab(r1)"]).action \
        == "grab(r3)"
