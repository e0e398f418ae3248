"""Goals on exact states and their rewards."""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pbi.errors import InputError
from pbi.reasoning.frontier import FactoredFrontier
from pbi.reasoning.goals import Goal, clearance_holds, compile_goal, goal_from_json, goal_literals
from pbi.reasoning.grounding import ground_rules
from pbi.reasoning.simulator import random_blocks_state
from pbi.symbols.rules import load_rules
from pbi.symbols.state import State

DATA = Path(__file__).parent / "data" / "reasoning"


def state(facts, colours):
    objs = ["t"] + sorted(colours)
    return State.from_json({"objects": objs, "facts": ["table(t)"] + facts,
                            "values": {f"colour({x})": c for x, c in colours.items()}})


COLOURS = {"r1": 1, "r2": 1, "g1": 2}


def test_clearance_by_hand():
    assert clearance_holds(state(["on(r1,t)", "on(r2,r1)", "on(g1,t)"], COLOURS))
    # two red piles
    assert not clearance_holds(state(["on(r1,t)", "on(r2,t)", "on(g1,t)"], COLOURS))
    # red pile on the green one
    assert not clearance_holds(state(["on(g1,t)", "on(r1,g1)", "on(r2,r1)"], COLOURS))
    # something in hand
    assert not clearance_holds(state(["on(r1,t)", "on(r2,r1)", "inhand(g1)"], COLOURS))


def test_goal_json_errors_name_the_field():
    with pytest.raises(InputError, match=r"g\.json: literals\[1\]"):
        goal_from_json({"literals": ["on(a,b)", "on(X,b)"]}, "g.json")
    with pytest.raises(InputError, match=r"g\.json: builtin"):
        goal_from_json({"builtin": "tidy"}, "g.json")
    with pytest.raises(InputError, match="exactly one field"):
        goal_from_json({"literals": [], "builtin": "clearance"}, "g.json")
    assert goal_from_json({"builtin": "clearance"}).builtin == "clearance"


@pytest.fixture(scope="module")
def rules():
    return load_rules(DATA / "rules_upright.json")


def test_clearance_reward_by_hand(rules):
    goal = Goal(builtin="clearance")
    s = state(["on(g1,t)", "on(r1,g1)", "on(r2,t)"], COLOURS)
    model, bits = ground_rules(rules, s, goal_literals(goal, s))
    g = compile_goal(goal, model, s)
    # g1 and r2 good at depth 1, r1 on a foreign object: (1 + 1 - 1) / (3 + 1)
    assert g.reward_bits(model, bits) == pytest.approx(0.25)
    s2 = state(["on(g1,t)", "on(r1,r2)", "on(r2,t)"], COLOURS)
    assert g.reward_bits(model, model.encode(str(a) for a in s2.facts)) == pytest.approx(1.0)


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 7), st.integers(1, 3), st.integers(0, 10_000))
def test_reward_is_one_exactly_at_the_goal(rules, n, colours, seed):
    rng = np.random.default_rng(seed)
    s = random_blocks_state(n, rng, n_colours=colours)
    goal = Goal(builtin="clearance")
    model, bits = ground_rules(rules, s, goal_literals(goal, s))
    g = compile_goal(goal, model, s)
    r = g.reward_bits(model, bits)
    assert g.satisfied(model, bits) == goal.satisfied(s)
    if goal.satisfied(s):
        assert r == pytest.approx(1.0)
    else:
        assert r < 1.0 - 1e-9
    # the belief reward of an exact state is the exact reward
    ff = FactoredFrontier(model)
    assert g.reward_belief(ff.extend(model.vector(bits)[None, :]))[0] == pytest.approx(r)


def test_literal_goal_reward(rules):
    s = state(["on(g1,t)", "on(r1,g1)", "on(r2,t)"], COLOURS)
    goal = goal_from_json({"literals": ["on(r1,r2)", "-inhand(r1)", "on(g1,t)", "clear(r2)"]})
    model, bits = ground_rules(rules, s, goal_literals(goal, s))
    g = compile_goal(goal, model, s)
    # three of four hold: ½·0 + ½·¾
    assert g.reward_bits(model, bits) == pytest.approx(0.375)
    ff = FactoredFrontier(model)
    b = model.vector(bits)
    b[model.atom_index("on(r1,r2)")] = 0.5
    b[model.atom_index("on(r1,g1)")] = 0.5
    # clear(r2) = 1 − b(on(r1,r2)) under the factorisation: m = (0.5, 1, 1, 0.5)
    expected = 0.5 * 0.25 + 0.5 * 0.75
    assert g.reward_belief(ff.extend(b[None, :]))[0] == pytest.approx(expected)


def test_regression_shaping_by_hand(rules):
    from pbi.symbols.state import load_state

    s = load_state(DATA / "state_paper.json")
    goal = goal_from_json({"literals": ["on(r1,r2)"]})
    model, bits = ground_rules(rules, s, goal_literals(goal, s))
    g = compile_goal(goal, model, s)
    # puton(r2) achieves it from clear(r2), upright(r2) (both hold) and inhand(r1), which
    # grab(r1) achieves from clear(r1), inhandNil(), on(r1,g1) (all hold): V(inhand(r1)) = κ,
    # V(on(r1,r2)) = κ·1·1·κ = ¼, and R = ½·0 + ½·¼
    assert g.reward_bits(model, bits) == pytest.approx(1 / 8)
    ff = FactoredFrontier(model)
    assert g.reward_belief(ff.extend(model.vector(bits)[None, :]))[0] == pytest.approx(1 / 8)


def test_towers_are_credited_from_the_bottom(rules):
    goal = goal_from_json({"literals": ["on(a,b)", "on(b,c)"]})
    base = ["table(t)", "block(a)", "block(b)", "block(c)", "upright(a)", "upright(b)",
            "upright(c)"]

    def reward(facts):
        s = State.from_json({"objects": ["t", "a", "b", "c"], "facts": base + facts})
        model, bits = ground_rules(rules, s, goal_literals(goal, s))
        return compile_goal(goal, model, s).reward_bits(model, bits)

    bottom_first = reward(["on(b,c)", "on(c,t)", "on(a,t)"])
    top_first = reward(["on(a,b)", "on(b,t)", "on(c,t)"])
    assert bottom_first > top_first
    assert reward(["on(a,b)", "on(b,c)", "on(c,t)"]) == pytest.approx(1.0)
