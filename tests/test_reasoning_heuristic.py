"""h_add on exact states and factored beliefs against hand-computed values; the compiled
successors, the relevance abstraction and value iteration against their plain versions."""

from pathlib import Path

import numpy as np
import pytest

from pbi.data import packaged_path
from pbi.reasoning.ground import GroundModel, GroundOutcome, GroundRule
from pbi.reasoning.heuristic import DEAD_END, RelaxedDistance
from pbi.reasoning.mdp import Abstraction, Transitions
from pbi.reasoning.ppddl import load_ppddl, ppddl_goal
from pbi.reasoning.value_iteration import optimal_goal_probability, reachable

DATA = Path(__file__).parent / "data" / "ppddl"
BENCH = packaged_path("ppddl")


def chain_model() -> GroundModel:
    # r0: {} → a0;  r1: a0 → a1;  r2: a0 ∧ a1 → a2 (or, 1 time in 2, nothing);  r3: ¬a2 → a3
    o = GroundOutcome
    rules = (GroundRule(0, (), (), (o(1.0, (0,), ()),), 0.0, 0),
             GroundRule(1, (0,), (), (o(1.0, (1,), ()),), 0.0, 1),
             GroundRule(2, (0, 1), (), (o(0.5, (2,), ()), o(0.5, (), ())), 0.0, 2),
             GroundRule(3, (), (2,), (o(1.0, (3,), ()),), 0.0, 3))
    return GroundModel(objects=(), atoms=("a0()", "a1()", "a2()", "a3()", "a4()"), derived=(),
                       actions=("r0", "r1", "r2", "r3"), rules=rules, exclusive=True)


def test_hadd_of_exact_states_by_hand():
    m = chain_model()
    h = RelaxedDistance(m, [((2,), ())])
    # from nothing: c(a0) = 1, c(a1) = 1 + 1, c(a2) = 1 + c(a0) + c(a1) = 4 (h_max would be 3)
    # with a0: c(a2) = 1 + 0 + 1 = 2; with a0, a1: 1; with a2: 0
    states = [0b00000, 0b00001, 0b00011, 0b00100]
    assert h.of_states(states) == pytest.approx([4.0, 2.0, 1.0, 0.0])
    # the numpy sweeps (used for beliefs) agree with the compiled ones on exact states
    assert h.distance(h.extended(states)) == pytest.approx([4.0, 2.0, 1.0, 0.0])
    # a negative goal literal: ¬a0 has no achiever, so it is a dead end once a0 holds
    neg = RelaxedDistance(m, [((), (0,))])
    assert neg.of_states([0b0, 0b1]) == pytest.approx([0.0, DEAD_END])
    # nothing achieves a4
    assert RelaxedDistance(m, [((4,), ())]).of_states([0]) == pytest.approx([DEAD_END])
    # a disjunction of cubes: the cheaper one
    assert RelaxedDistance(m, [((2,), ()), ((1,), ())]).of_states([0]) == pytest.approx([2.0])


def test_hadd_over_a_factored_belief_by_hand():
    m = chain_model()
    h = RelaxedDistance(m, [((2,), ())])
    b = np.array([[0.5, 0.0, 0.0, 0.0, 0.0]])
    ext = np.concatenate([b, [[1.0, 0.0]]], axis=1)
    # c(a0) = (1 − ½)·1 = ½,  c(a1) = 1·(1 + ½) = 3/2,  c(a2) = 1·(1 + ½ + 3/2) = 3
    c = h.literal_costs(ext)
    assert c[0, 0] == pytest.approx(0.5) and c[0, 1] == pytest.approx(1.5)
    assert h.distance(ext) == pytest.approx([3.0])


PROBLEMS = [("tire-domain.pddl", "tire-spare.pddl"), ("boom-domain.pddl", "boom-fresh.pddl"),
            ("adl-domain.pddl", "adl-problem.pddl")]


@pytest.mark.parametrize("domain,problem", PROBLEMS)
def test_compiled_successors_equal_the_model_semantics(domain, problem):
    gp = load_ppddl(DATA / domain, DATA / problem)
    t = Transitions(gp.model)
    assert t.fast
    states, _ = reachable(gp.model, ppddl_goal(gp), gp.initial, abstraction=None)
    for s in states:
        fast = sorted((a, s2, round(p, 12)) for a, d in t._fast(s) for p, s2 in d)
        slow = sorted((a, s2, round(p, 12)) for a, d in t._slow(s) for p, s2 in d)
        assert fast == slow


@pytest.mark.parametrize("paths", [
    (DATA / "tire-domain.pddl", DATA / "tire-spare.pddl"),
    (DATA / "boom-domain.pddl", DATA / "boom-fresh.pddl"),
    (BENCH / "triangle-tireworld" / "domain.pddl", BENCH / "triangle-tireworld" / "p02.pddl"),
    (BENCH / "tireworld" / "domain.pddl", BENCH / "tireworld" / "p01.pddl"),
])
def test_the_relevance_abstraction_keeps_the_optimum(paths):
    gp = load_ppddl(*paths)
    goal = ppddl_goal(gp)
    for horizon in (6, 40):
        full = optimal_goal_probability(gp.model, goal, gp.initial, horizon, abstract=False)
        abstract = optimal_goal_probability(gp.model, goal, gp.initial, horizon, abstract=True)
        assert abstract.value == pytest.approx(full.value, abs=1e-9)
        assert abstract.states <= full.states


def test_used_spares_behind_one_way_roads_stop_mattering():
    gp = load_ppddl(BENCH / "triangle-tireworld" / "domain.pddl",
                    BENCH / "triangle-tireworld" / "p02.pddl")
    m = gp.model
    ab = Abstraction(m, ppddl_goal(gp).atoms(m))
    at = {a: i for i, a in enumerate(m.atoms)}
    s = m.encode(["vehicle-at(l-1-3)", "not-flattire()", "spare-in(l-2-1)", "spare-in(l-2-3)"])
    key = m.decode(ab.key(s))
    # l-2-1 can never be reached again from l-1-3; l-2-3 can
    assert "spare-in(l-2-1)" not in key and "spare-in(l-2-3)" in key
    assert {"vehicle-at(l-1-3)", "not-flattire()"} <= key
    assert at["spare-in(l-2-1)"] >= 0
