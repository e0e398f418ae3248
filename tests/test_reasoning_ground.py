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
