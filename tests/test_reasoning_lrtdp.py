"""The competition-strength planner (LRTDP with dead ends) and PRADA's value estimate at the
horizon and growing horizon, on small problems whose answers are known."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pbi.data import packaged_path
from pbi.reasoning.decision import PlannerSettings
from pbi.reasoning.goals import goal_from_json, goal_literals
from pbi.reasoning.heuristic import DEAD_END
from pbi.reasoning.ppddl import load_ppddl, ppddl_goal
from pbi.reasoning.registry import make_planner
from pbi.reasoning.simulator import run_ppddl_episode
from pbi.reasoning.value_iteration import optimal_goal_probability
from pbi.symbols.rules import load_rules
from pbi.symbols.state import State

DATA = Path(__file__).parent / "data" / "ppddl"
BENCH = packaged_path("ppddl")


def episodes(name, settings, problem, n, max_steps=40, seed=0):
    planner = make_planner(name, settings, seed=seed)
    goal = ppddl_goal(problem)
    rng = np.random.default_rng(seed + 1)
    return [run_ppddl_episode(planner, problem, goal, rng, max_steps) for _ in range(n)]


def test_lrtdp_takes_the_safe_road_when_the_short_one_risks_a_dead_end():
    gp = load_ppddl(DATA / "tire-domain.pddl", DATA / "tire-choice.pddl")
    d = make_planner("lrtdp", PlannerSettings(samples=50)).decide(gp.model, ppddl_goal(gp),
                                                                  gp.initial)
    assert d.action == "move-car(a,x)"
    assert d.value == pytest.approx(1.0)  # its estimate of the success probability
    assert all(r.success for r in episodes("lrtdp", PlannerSettings(samples=50), gp, 20))


def test_lrtdp_reaches_the_optimum_of_the_small_problems():
    for domain, problem, optimum in (("boom-domain.pddl", "boom-fresh.pddl", 0.9),
                                     ("tire-domain.pddl", "tire-chain3.pddl", 0.25),
                                     ("tire-domain.pddl", "tire-spare.pddl", 1.0)):
        gp = load_ppddl(DATA / domain, DATA / problem)
        vi = optimal_goal_probability(gp.model, ppddl_goal(gp), gp.initial)
        assert vi.value == pytest.approx(optimum)
        planner = make_planner("lrtdp", PlannerSettings(samples=200))
        d = planner.decide(gp.model, ppddl_goal(gp), gp.initial)
        # the initial state is solved: its estimate is the optimum
        assert d.value == pytest.approx(optimum, abs=1e-3)


def test_lrtdp_gives_up_only_where_nothing_can_reach_the_goal():
    gp = load_ppddl(DATA / "tire-domain.pddl", DATA / "tire-chain2.pddl")
    m = gp.model
    flat_at_b = m.encode(["vehicle-at(b)"])  # a flat tyre and no spare anywhere
    d = make_planner("lrtdp").decide(m, ppddl_goal(gp), flat_at_b)
    assert d.action is None and "goal can be reached" in d.reason
    # from the start it acts: the goal is reached with probability 1/2
    d = make_planner("lrtdp").decide(m, ppddl_goal(gp), gp.initial)
    assert d.action == "move-car(a,b)" and d.value == pytest.approx(0.5, abs=1e-3)


def test_lrtdp_solves_the_triangle_tire_worlds():
    for k in (1, 3):
        gp = load_ppddl(BENCH / "triangle-tireworld" / "domain.pddl",
                        BENCH / "triangle-tireworld" / f"p{k:02d}.pddl")
        runs = episodes("lrtdp", PlannerSettings(samples=50), gp, 10, max_steps=100)
        assert all(r.success for r in runs)


def test_lrtdp_keeps_the_labelled_action_of_a_solved_state():
    # h_add overestimates, so values can fall after a state is labelled solved and make an
    # action look better whose outcomes were never searched; on p04 with this seed that
    # action ran into a dead end in the third episode
    gp = load_ppddl(BENCH / "triangle-tireworld" / "domain.pddl",
                    BENCH / "triangle-tireworld" / "p04.pddl")
    settings = PlannerSettings(samples=100, time_limit_s=None)
    assert all(r.success for r in episodes("lrtdp", settings, gp, 30, max_steps=100, seed=3))
    planner = make_planner("lrtdp", settings, seed=3)
    goal = ppddl_goal(gp)
    first = planner.decide(gp.model, goal, gp.initial)
    search = planner.search(gp.model, goal)
    s = search.key(gp.initial)
    assert s in search.solved
    labelled = search.greedy[s]
    for a, dist in search.successors(s):  # every other action now looks free
        if a != labelled:
            for _, s2 in dist:
                search.value[s2] = 0.0
    assert planner.decide(gp.model, goal, gp.initial).action == first.action


def test_lrtdp_finds_the_traps_its_heuristic_cannot_see():
    # the learned rules can knock the held object off the table, from where the clearance goal
    # is out of reach; the clearance count never says so, and the values of those states
    # would climb by one per backup while trials ran into them (the agent then alternated
    # between putting g1 on g2 and g2 on g1)
    rules = load_rules(packaged_path("rules") / "blocksworld.json")
    goal = goal_from_json({"builtin": "clearance"})
    state = State.from_json({
        "objects": ["t", "r1", "g1", "g2"],
        "facts": ["block(g1)", "block(g2)", "block(r1)", "inhand(g1)", "on(g2,t)", "on(r1,t)",
                  "table(t)", "upright(g1)", "upright(g2)", "upright(r1)"],
        "values": {"colour(g1)": 2, "colour(g2)": 2, "colour(r1)": 1, "size(g1)": 1,
                   "size(g2)": 2, "size(r1)": 2}}, "test")
    planner = make_planner("lrtdp", PlannerSettings(samples=100, time_limit_s=None))
    model, bits = planner.grounding.ground(rules, state, goal_literals(goal, state))
    compiled = planner.grounding.compile_goal(goal, model, state)
    d = planner.decide(model, compiled, bits)
    search = planner.search(model, compiled)
    assert search.key(bits) in search.solved  # within 100 trials
    assert d.action == "puton(g2)"
    fell = [x for x in search.value if any(a.startswith("out(") for a in model.decode(x))]
    assert fell and all(search.value[x] == DEAD_END for x in fell)
    assert 0.9 < d.value < 1.0  # the rules' risk of dropping it


def test_prada_sees_beyond_its_horizon_with_the_leaf_value_or_a_growing_horizon():
    gp = load_ppddl(DATA / "line.pddl")  # the goal is 11 moves away
    goal = ppddl_goal(gp)
    short = PlannerSettings(horizon=2, samples=300, objective="final")
    plain = make_planner("prada", short).decide(gp.model, goal, gp.initial)
    assert plain.action is None  # nothing within two moves shows any progress
    for settings in (PlannerSettings(horizon=2, samples=300, objective="final",
                                     leaf_value=True),
                     PlannerSettings(horizon=2, samples=1000, objective="final",
                                     max_horizon=16)):
        d = make_planner("prada", settings).decide(gp.model, goal, gp.initial)
        assert d.action == "walk(r1,r2)"
    assert all(r.success for r in episodes("prada-leaf", replace(short, samples=100), gp, 1))
