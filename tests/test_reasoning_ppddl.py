"""The PPDDL reader, its grounding, and the value-iteration oracle against hand-computed values."""

from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from pbi.data import packaged_path
from pbi.errors import InputError
from pbi.reasoning.ppddl import load_ppddl, ppddl_goal, read_ppddl
from pbi.reasoning.ppddl.reader import read_file
from pbi.reasoning.ppddl.sexpr import SList, parse_sexpr
from pbi.reasoning.value_iteration import optimal_goal_probability

DATA = Path(__file__).parent / "data" / "ppddl"
BENCH = packaged_path("ppddl")


def optimum(domain, problem, horizon=None):
    gp = load_ppddl(DATA / domain, DATA / problem)
    return optimal_goal_probability(gp.model, ppddl_goal(gp), gp.initial, horizon=horizon).value


def test_chain_without_spare_needs_the_first_move_intact():
    assert optimum("tire-domain.pddl", "tire-chain2.pddl") == pytest.approx(0.5)


def test_two_risky_moves_quarter():
    assert optimum("tire-domain.pddl", "tire-chain3.pddl") == pytest.approx(0.25)


def test_spare_value_depends_on_the_horizon():
    # no flat at b: 2 moves; flat at b (1/2): move, load, change, move = 4 actions
    assert optimum("tire-domain.pddl", "tire-spare.pddl", horizon=1) == pytest.approx(0.0)
    assert optimum("tire-domain.pddl", "tire-spare.pddl", horizon=2) == pytest.approx(0.5)
    assert optimum("tire-domain.pddl", "tire-spare.pddl", horizon=3) == pytest.approx(0.5)
    assert optimum("tire-domain.pddl", "tire-spare.pddl", horizon=4) == pytest.approx(1.0)
    assert optimum("tire-domain.pddl", "tire-spare.pddl") == pytest.approx(1.0)


def test_conditional_detonation():
    assert optimum("boom-domain.pddl", "boom-fresh.pddl") == pytest.approx(0.9)
    assert optimum("boom-domain.pddl", "boom-spent.pddl") == pytest.approx(1.0)


def test_when_effect_splits_into_exclusive_rules():
    gp = load_ppddl(DATA / "boom-domain.pddl", DATA / "boom-fresh.pddl")
    m = gp.model
    assert m.exclusive
    a = m.action_index("put-on-block(b1,b2)")
    rules = [m.rules[r] for r in m.rules_of(a)]
    nd = m.atom_index("no-detonated(b1)")
    # one case with the condition true (two outcomes 9/10, 1/10), one with it false
    assert sorted(len(r.outcomes) for r in rules) == [1, 2]
    cond_true = next(r for r in rules if nd in r.pos)
    cond_false = next(r for r in rules if nd in r.neg)
    assert sorted(o.p for o in cond_true.outcomes) == pytest.approx([0.1, 0.9])
    assert [o.p for o in cond_false.outcomes] == pytest.approx([1.0])
    for r in rules:
        assert sum(o.p for o in r.outcomes) + r.p_noise == pytest.approx(1.0)


def test_static_preconditions_are_pruned():
    gp = load_ppddl(DATA / "tire-domain.pddl", DATA / "tire-chain2.pddl")
    # road is static: only the two roads give move actions
    moves = [a for a in gp.model.actions if a.startswith("move-car")]
    assert moves == ["move-car(a,b)", "move-car(b,c)"]
    assert not any(a.startswith("road") for a in gp.model.atoms)


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


DOMAIN_OK = """(define (domain d)
  (:requirements :strips)
  (:predicates (p ?x) (q))
  (:action a :parameters (?x) :precondition (p ?x) :effect (q)))
"""


def test_error_names_the_line_of_an_unknown_predicate(tmp_path):
    text = DOMAIN_OK.replace(":effect (q)", ":effect\n   (r)")
    p = write(tmp_path, "dom.pddl", text)
    with pytest.raises(InputError, match=r"dom\.pddl:5: unknown predicate r"):
        read_file(p)


def test_error_names_the_line_of_an_unclosed_parenthesis(tmp_path):
    p = write(tmp_path, "dom.pddl", "(define (domain d)\n\n  (:predicates (p ?x)\n")
    with pytest.raises(InputError, match=r"dom\.pddl:3: '\(' opened here is never closed"):
        read_file(p)


def test_error_names_the_line_of_a_bad_probability(tmp_path):
    text = DOMAIN_OK.replace(":effect (q)", ":effect (probabilistic\n 0.7 (q)\n 0.6 (not (q)))")
    p = write(tmp_path, "dom.pddl", text)
    with pytest.raises(InputError, match=r"dom\.pddl:4: probabilities sum to 1\.3 > 1"):
        read_file(p)


def test_error_names_the_line_of_an_unsupported_construct(tmp_path):
    text = DOMAIN_OK.replace(":precondition (p ?x)", ":precondition\n (or (p ?x) (q))")
    d = write(tmp_path, "dom.pddl", text)
    prob = write(tmp_path, "prob.pddl", "(define (problem x) (:domain d) (:objects o1)\n"
                 " (:init (p o1)) (:goal (q)))\n")
    with pytest.raises(InputError, match=r"dom\.pddl:5: 'or' is not supported"):
        load_ppddl(d, prob)


def test_problem_errors_name_the_line(tmp_path):
    d = write(tmp_path, "dom.pddl", DOMAIN_OK)
    prob = write(tmp_path, "prob.pddl", "(define (problem x) (:domain d)\n (:objects o1)\n"
                 " (:init (p o1)\n   (p o1 o1))\n (:goal (q)))\n")
    with pytest.raises(InputError, match=r"prob\.pddl:4: p takes 1 arguments, found 2"):
        read_ppddl(d, prob)


def test_the_benchmark_problems_ground():
    for dom in ("exploding-blocks", "triangle-tire"):
        for prob in sorted((BENCH / dom).glob("p*.pddl")):
            gp = load_ppddl(BENCH / dom / "domain.pddl", prob)
            assert gp.model.rules and gp.goal_pos


# ---- the s-expression parser (property tests) -----------------------------------------------
symbols = st.from_regex(r"[a-z?:][a-z0-9\-_]{0,6}", fullmatch=True)
trees = st.recursive(symbols, lambda kids: st.lists(kids, max_size=4), max_leaves=20)


def render(t, sep) -> str:
    if isinstance(t, str):
        return t
    return "(" + sep.join(render(x, sep) for x in t) + ")"


def plain(t):
    return [plain(x) for x in t] if isinstance(t, list) else str(t)


@given(st.lists(trees, max_size=4), st.sampled_from([" ", "\n", " ; note\n", "\t"]))
def test_sexpr_round_trip(items, sep):
    text = render(items, sep)
    parsed = parse_sexpr(text, "x.pddl")
    assert isinstance(parsed, SList)
    assert plain(parsed) == plain(items)


@given(st.lists(trees, min_size=1, max_size=3))
def test_sexpr_missing_close_is_an_error(items):
    text = render(items, "\n")[:-1]
    with pytest.raises(InputError, match=r"x\.pddl:\d+:"):
        parse_sexpr(text, "x.pddl")


def test_competition_style_sections_are_read(tmp_path):
    # an action without :parameters, rational probabilities, :goal-reward and :metric
    d = write(tmp_path, "d.pddl", """; comment line
(define (domain T)
  (:requirements :typing :strips :equality :probabilistic-effects :rewards)
  (:types location)
  (:predicates (AT ?l - location) (road ?a ?b - location) (ok) (spare))
  (:action MOVE :parameters (?a - location ?b - location)
     :precondition (and (at ?a) (road ?a ?b) (ok) (not (= ?a ?b)))
     :effect (and (at ?b) (not (at ?a)) (probabilistic 1/4 (not (ok)))))
  (:action fix :precondition (spare)
     :effect (probabilistic 0.5 (and (ok) (not (spare))))))""")
    p = write(tmp_path, "p.pddl", """(define (problem p1) (:domain t)
  (:objects x y - location)
  (:init (at x) (road x y) (ok) (spare))
  (:goal (at y)) (:goal-reward 1) (:metric maximize (reward)))""")
    gp = load_ppddl(d, p)
    assert "fix()" in gp.model.actions and "move(x,y)" in gp.model.actions
    assert optimal_goal_probability(gp.model, ppddl_goal(gp), gp.initial).value == \
        pytest.approx(1.0)
