"""PRADA's factored frontier against exact enumeration, and the planners on the paper's scene."""

import itertools
from pathlib import Path

import numpy as np
import pytest

from pbi.reasoning.decision import PlannerSettings
from pbi.reasoning.frontier import FactoredFrontier, _poisson_binomial_cdf
from pbi.reasoning.goals import Goal, compile_goal, goal_literals
from pbi.reasoning.ground import Derived, GroundModel, GroundOutcome, GroundRule
from pbi.reasoning.grounding import ground_rules
from pbi.reasoning.registry import make_planner, plan_state
from pbi.symbols.likelihood import covering_rule
from pbi.symbols.literal import parse_atom
from pbi.symbols.rules import load_rules
from pbi.symbols.state import load_state

DATA = Path(__file__).parent / "data" / "reasoning"


def exact_next_marginals(model: GroundModel, belief: np.ndarray, action: int) -> np.ndarray:
    """Σ_s Π_i b(s_i) Σ_{s'} P(s'|s,a) s' by enumerating all 2^L states."""
    L = model.n_atoms
    out = np.zeros(L)
    for bits_tuple in itertools.product([0, 1], repeat=L):
        bits = sum(b << i for i, b in enumerate(bits_tuple))
        p_s = np.prod([belief[i] if b else 1 - belief[i] for i, b in enumerate(bits_tuple)])
        for p, nxt in model.outcomes(bits, action):
            out += p_s * p * np.array([(nxt >> i) & 1 for i in range(L)])
    return out


def toy_model() -> GroundModel:
    # atoms 0..5; derived 6 = none(4, 5). Action 0 has two rules whose contexts use disjoint
    # literals that the other rule does not change (so a product belief gives the exact
    # P(unique rule)); action 1 has one rule with a derived context.
    o = GroundOutcome
    rules = (
        GroundRule(0, (0,), (1,), (o(0.6, (2,), (0,)), o(0.3, (3,), ())), 0.1, 0),
        GroundRule(0, (4,), (), (o(0.8, (3,), (4,)),), 0.2, 1),
        GroundRule(1, (6, 2), (), (o(0.7, (5,), (2,)), o(0.3, (), ())), 0.0, 2),
    )
    return GroundModel(objects=(), atoms=tuple(f"p{i}()" for i in range(6)),
                       derived=(Derived("none45", "none", (4, 5)),), actions=("a", "b"),
                       rules=rules, default_p_noise=0.0)


@pytest.mark.parametrize("seed", range(5))
def test_one_step_marginals_equal_exact_enumeration(seed):
    model = toy_model()
    ff = FactoredFrontier(model, noise_spread=0.0)
    rng = np.random.default_rng(seed)
    b = rng.uniform(0.05, 0.95, size=model.n_atoms)
    ext = ff.extend(b[None, :])
    assert ext[0, 6] == pytest.approx((1 - b[4]) * (1 - b[5]))
    p_rule, w = ff.applicability(ext)
    phi0 = b[0] * (1 - b[1])
    phi1 = b[4]
    assert p_rule[0, 0] == pytest.approx(phi0 * (1 - phi1))
    assert p_rule[0, 1] == pytest.approx(phi1 * (1 - phi0))
    for act in (0, 1):
        pos = ff.a.act_pos[act]
        got = ff.step(b[None, :], ext, p_rule, np.array([pos]))[0]
        assert got == pytest.approx(exact_next_marginals(model, b, act), abs=1e-9)


def test_exact_states_stay_exact():
    model = toy_model()
    ff = FactoredFrontier(model, noise_spread=0.0)
    for bits in range(2 ** model.n_atoms):
        b = model.vector(bits)
        ext = ff.extend(b[None, :])
        p_rule, _ = ff.applicability(ext)
        for act in (0, 1):
            got = ff.step(b[None, :], ext, p_rule, np.array([ff.a.act_pos[act]]))[0]
            assert got == pytest.approx(exact_next_marginals(model, b, act), abs=1e-9)


def test_poisson_binomial():
    d = _poisson_binomial_cdf(np.array([[0.5, 0.2]]))[0]
    assert d == pytest.approx([0.4, 0.5, 0.1])


@pytest.fixture(scope="module")
def paper():
    return load_rules(DATA / "rules_upright.json"), load_state(DATA / "state_paper.json")


def most_likely_run(planner, rules, goal, state, max_steps=12):
    """Replan after every action; the world takes each rule's most probable outcome."""
    actions = []
    for _ in range(max_steps):
        if goal.satisfied(state):
            break
        d = plan_state(planner, rules, goal, state)
        if d.action is None:
            break
        actions.append(d.action)
        rule, binding = covering_rule(rules, state, parse_atom(d.action))
        best = max(rule.outcomes, key=lambda o: o.p)
        state = state.apply(c.substitute(binding) for c in best.changes)
    return actions, goal.satisfied(state)


@pytest.mark.parametrize("name", ["prada", "a-prada"])
def test_prada_solves_the_paper_scene_in_three_grab_and_place_actions(paper, name):
    rules, state = paper
    goal = Goal(builtin="clearance")
    assert not goal.satisfied(state)
    actions, solved = most_likely_run(make_planner(name, seed=3), rules, goal, state)
    assert solved
    assert len(actions) == 6
    assert [a.split("(")[0] for a in actions] == ["grab", "puton"] * 3
    # the reds go onto r2 (r1 and r3 stand on greens), then one green onto the other
    assert {actions[0], actions[2]} == {"grab(r1)", "grab(r3)"}
    assert actions[1] == "puton(r2)"
    assert actions[4] in ("grab(g1)", "grab(g2)")


def test_sst_solves_the_paper_scene(paper):
    rules, state = paper
    goal = Goal(builtin="clearance")
    planner = make_planner("sst", PlannerSettings(horizon=4), seed=3)
    actions, solved = most_likely_run(planner, rules, goal, state)
    assert solved and len(actions) == 6


def test_uct_starts_by_unstacking_a_red(paper):
    rules, state = paper
    goal = Goal(builtin="clearance")
    d = plan_state(make_planner("uct", PlannerSettings(samples=400), seed=3), rules, goal, state)
    assert d.action in ("grab(r1)", "grab(r3)")


def test_prada_is_deterministic_given_the_seed(paper):
    rules, state = paper
    goal = Goal(builtin="clearance")
    d1 = plan_state(make_planner("prada", seed=11), rules, goal, state)
    d2 = plan_state(make_planner("prada", seed=11), rules, goal, state)
    assert d1.plan == d2.plan and d1.value == d2.value


def test_a_prada_value_is_the_value_of_its_plan(paper):
    rules, state = paper
    goal = Goal(builtin="clearance")
    model, bits = ground_rules(rules, state, goal_literals(goal, state))
    gg = compile_goal(goal, model, state)
    planner = make_planner("a-prada", seed=5)
    d = planner.decide(model, gg, bits)
    ff = FactoredFrontier(model)
    plan = np.full((1, 5), -1)
    plan[0, : len(d.plan)] = [ff.a.act_pos[model.action_index(a)] for a in d.plan]
    assert planner.evaluate(ff, gg, model.vector(bits), plan)[0] == pytest.approx(d.value)


@pytest.mark.parametrize("name", ["prada", "a-prada", "uct", "sst"])
def test_no_action_when_the_goal_holds(paper, name):
    rules, state = paper
    goal = Goal(literals=(parse_literal_("on(r1,g1)"),))
    d = plan_state(make_planner(name), rules, goal, state)
    assert d.action is None and d.plan == () and "already" in d.reason


def parse_literal_(text):
    from pbi.symbols.literal import parse_literal

    return parse_literal(text)


def test_derived_marginals_of_exact_states_are_exact():
    import json

    from pbi.reasoning.simulator import random_blocks_state
    from pbi.symbols.rules import RuleSet

    rules = RuleSet.from_json(json.loads("""{"format": "pbi-rules/1", "p_min": 1e-10,
      "default": {"p_noise": 0.1},
      "rules": [
        {"action": "grab(X)", "context": ["clear(X)", "inhandNil()", "on(X,Y)", "height(X)<2",
                                          "size(X)<2"],
         "outcomes": [{"p": 0.9, "changes": ["inhand(X)", "-on(X,Y)"]}], "p_noise": 0.1},
        {"action": "puton(X)", "context": ["inhand(Y)", "-above(X,Y)", "clear(X)"],
         "outcomes": [{"p": 0.9, "changes": ["on(Y,X)", "-inhand(Y)"]}], "p_noise": 0.1}]}"""))
    rng = np.random.default_rng(7)
    kinds = set()
    for _ in range(10):
        s = random_blocks_state(5, rng)
        model, bits = ground_rules(rules, s)
        kinds |= {d.kind for d in model.derived}
        ext = FactoredFrontier(model).extend(model.vector(bits)[None, :])[0]
        for d in range(len(model.derived)):
            assert ext[model.n_atoms + d] == pytest.approx(float(model.derived_holds(bits, d)))
        for k, a in enumerate(model.actions):
            r = model.covering(bits, k)
            cover = covering_rule(rules, s, parse_atom(a))
            assert (r is None) == (cover is None)
    assert kinds == {"none", "above", "height"}
