"""States with beliefs: the format (errors name the entry), planning from marginals, the
diagnosis of a no_plan, and episodes that start from a belief."""

import json
from pathlib import Path

import numpy as np
import pytest

from pbi.errors import InputError
from pbi.reasoning.beliefs import decide_from_belief, marginals, unsupported
from pbi.reasoning.decision import PlannerSettings
from pbi.reasoning.frontier import FactoredFrontier
from pbi.reasoning.goals import Goal, goal_from_json, goal_literals
from pbi.reasoning.registry import make_planner, plan_state
from pbi.reasoning.simulator import run_episode, sample_world
from pbi.symbols.literal import parse_atom
from pbi.symbols.rules import load_rules
from pbi.symbols.state import State, load_state

DATA = Path(__file__).parent / "data" / "reasoning"

BELIEF = {"objects": ["t", "a", "b", "h1"],
          "facts": ["table(t)", "block(a)", "block(b)", "on(a,t)", "upright(a)"],
          "values": {"size(a)": 2, "size(b)": 1, "colour(a)": 1, "colour(b)": 2},
          "beliefs": {"on(b,a)": 0.85, "on(b,h1)": 0.1, "upright(b)": 0.9, "block(h1)": 0.6},
          "presence": {"h1": 0.6}}


@pytest.fixture(scope="module")
def rules():
    return load_rules(DATA / "rules_upright.json")


def test_a_belief_state_round_trips_and_an_exact_one_writes_no_beliefs():
    s = State.from_json(BELIEF)
    assert State.from_json(s.to_json()) == s
    assert s.to_json()["beliefs"] == {"block(h1)": 0.6, "on(b,a)": 0.85, "on(b,h1)": 0.1,
                                      "upright(b)": 0.9}
    exact = State.from_json({k: v for k, v in BELIEF.items() if k not in ("beliefs",
                                                                           "presence")})
    assert not exact.uncertain and set(exact.to_json()) == {"objects", "facts", "values"}


@pytest.mark.parametrize("entry,value,message", [
    ("on(b,a)", 1.0, r"beliefs\['on\(b,a\)'\]: expected a probability strictly between"),
    ("on(b,a)", 0, r"beliefs\['on\(b,a\)'\]: expected a probability strictly between"),
    ("on(b,a)", "high", r"beliefs\['on\(b,a\)'\]: expected a probability"),
    ("on(a,t)", 0.5, r"beliefs\['on\(a,t\)'\]: on\(a,t\) is also listed in facts"),
    ("clear(a)", 0.5, r"beliefs\['clear\(a\)'\]: clear is a derived symbol"),
    ("on(b,zz)", 0.5, r"beliefs\['on\(b,zz\)'\]: on\(b,zz\) names 'zz'"),
    ("on(X,a)", 0.5, r"beliefs\['on\(X,a\)'\]: on\(X,a\) is not ground"),
    ("-on(b,a)", 0.5, r"beliefs\['-on\(b,a\)'\]: expected a positive ground literal"),
    ("on(b,a", 0.5, r"beliefs\['on\(b,a'\]"),
])
def test_a_malformed_belief_entry_is_named(entry, value, message):
    obj = dict(BELIEF, beliefs={entry: value})
    with pytest.raises(InputError, match="state.json: " + message):
        State.from_json(obj, "state.json")


def test_a_malformed_presence_entry_is_named(tmp_path):
    path = tmp_path / "s.json"
    path.write_text(json.dumps(dict(BELIEF, presence={"h1": 1.5})))
    with pytest.raises(InputError, match=r"s\.json: presence\['h1'\]: expected a probability"):
        load_state(path)
    with pytest.raises(InputError, match=r"presence\['h9'\]: 'h9' is not in objects"):
        State.from_json(dict(BELIEF, presence={"h9": 0.5}))


def test_marginals_scale_the_literals_of_a_hypothesised_object(rules):
    s = State.from_json(dict(BELIEF, facts=BELIEF["facts"] + ["upright(h1)"],
                             beliefs=dict(BELIEF["beliefs"], **{"on(h1,t)": 0.9})))
    assert s.marginal(parse_atom("upright(h1)")) == pytest.approx(0.6)  # a fact, scaled
    assert s.marginal(parse_atom("on(b,h1)")) == pytest.approx(0.1)  # below the presence
    assert s.marginal(parse_atom("on(h1,t)")) == pytest.approx(0.6)  # capped by it
    planner = make_planner("prada")
    model, _ = planner.grounding.ground(rules, s)
    b = marginals(model, s)
    assert b[model.atom_index("upright(h1)")] == pytest.approx(0.6)
    assert b[model.atom_index("on(b,a)")] == pytest.approx(0.85)
    assert b[model.atom_index("on(a,t)")] == 1.0


def test_the_frontier_propagates_the_marginals(rules):
    # grab(b) applies when b is on something (deictic Y), clear, and the hand is free: only
    # on(b,a) is possible (0.85), so P(inhand(b)) after grab(b) is 0.85 · 0.8
    s = State.from_json(dict(BELIEF, beliefs={"on(b,a)": 0.85}, presence={}))
    planner = make_planner("prada", PlannerSettings(noise_spread=0.0))
    model, _ = planner.grounding.ground(rules, s)
    ff = FactoredFrontier(model, noise_spread=0.0)
    b = marginals(model, s)[None, :]
    ext = ff.extend(b)
    p, _ = ff.applicability(ext)
    after = ff.step(b, ext, p, np.array([ff.a.act_pos[model.action_index("grab(b)")]]))[0]
    assert after[model.atom_index("inhand(b)")] == pytest.approx(0.85 * 0.8)
    assert after[model.atom_index("on(b,a)")] == pytest.approx(0.85 * 0.2)


@pytest.mark.parametrize("name", ["prada", "a-prada", "prada-leaf", "lrtdp"])
def test_planning_from_marginals_that_are_all_0_or_1_equals_planning_from_the_facts(
        rules, name):
    state = load_state(DATA / "state_paper.json")
    goal = Goal(builtin="clearance")
    for g in (goal, goal_from_json(json.loads((DATA / "goal_tower.json").read_text()))):
        a = make_planner(name, seed=3)
        b = make_planner(name, seed=3)
        model, bits = a.grounding.ground(rules, state, goal_literals(g, state))
        compiled = a.grounding.compile_goal(g, model, state)
        from_facts = a.decide(model, compiled, bits)
        from_marginals = decide_from_belief(b, model, compiled, state)
        assert from_marginals.plan == from_facts.plan
        assert from_marginals.value == pytest.approx(from_facts.value)


def test_a_belief_state_is_planned_and_a_hidden_support_is_diagnosed(rules):
    s = State.from_json(BELIEF)
    goal = goal_from_json({"literals": ["on(b,t)"]})
    d = plan_state(make_planner("prada", seed=1), rules, goal, s)
    assert d.action == "grab(b)"  # b is probably on a: take it down
    assert unsupported(s) == ("b", "h1")  # b: 0.85 + 0.1 < 1; h1: nothing below it
    # a goal about the hypothesised object, which is not known to be a block: no plan
    d = plan_state(make_planner("prada", seed=1), rules, goal_from_json(
        {"literals": ["on(h1,a)"]}), s)
    assert d.action is None
    out = d.to_json()
    assert out["diagnosis"] == {"unreached": ["on(h1,a)"], "unsupported": ["b", "h1"]}


def test_an_exact_state_without_a_plan_is_diagnosed_too(rules):
    state = load_state(DATA / "state_paper.json")
    d = plan_state(make_planner("lrtdp"), rules, goal_from_json({"literals": ["on(t,r1)"]}),
                   state)
    assert d.action is None and d.diagnosis.unreached == ("on(t,r1)",)
    assert d.diagnosis.unsupported == ()
    reached = plan_state(make_planner("prada"), rules,
                         goal_from_json({"literals": ["on(r1,g1)"]}), state)
    assert reached.diagnosis is None and "diagnosis" not in reached.to_json()


def test_the_world_of_an_episode_is_drawn_from_the_belief(rules):
    s = State.from_json(BELIEF)
    rng = np.random.default_rng(0)
    worlds = [sample_world(s, rng) for _ in range(200)]
    with_h1 = [w for w in worlds if "h1" in w.objects]
    assert 0.45 < len(with_h1) / len(worlds) < 0.75  # presence 0.6
    for w in worlds:
        assert not w.uncertain
        assert all(x in w.objects for a in w.facts for x in a.args)
    on_ba = sum(parse_atom("on(b,a)") in w.facts for w in worlds) / len(worlds)
    assert 0.75 < on_ba < 0.95
    r = run_episode(make_planner("prada", seed=2), rules, goal_from_json(
        {"literals": ["on(b,t)"]}), s, np.random.default_rng(5), 10)
    assert r.steps >= 1 and r.actions[0] == "grab(b)"
