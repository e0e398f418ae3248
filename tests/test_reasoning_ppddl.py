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


def test_the_competition_constructs_ground_to_the_expected_optimum():
    # setup (light or tidy, work in both rooms) takes 3 actions, then every try is done with
    # probability 1/2 · 1/2: within H actions the goal holds with 1 − (3/4)^(H−3)
    for h, value in ((3, 0.0), (4, 0.25), (5, 0.4375)):
        assert optimum("adl-domain.pddl", "adl-problem.pddl", horizon=h) == pytest.approx(value)
    assert optimum("adl-domain.pddl", "adl-problem.pddl") == pytest.approx(1.0)


def test_quantifiers_either_types_and_constants_ground_as_written():
    gp = load_ppddl(DATA / "adl-domain.pddl", DATA / "adl-problem.pddl")
    m = gp.model
    # 'either hammer saw' binds both tools; the constant shed is a room like the kitchen
    assert {"try(h)", "try(s)", "work(kitchen)", "work(shed)"} <= set(m.actions)
    # exists ?t (in ?t shed) or (lit shed): three disjoint cases of work(kitchen)
    rules = [m.rules[r] for r in m.rules_of(m.action_index("work(kitchen)"))]
    assert len(rules) == 3
    for r in rules:
        assert [o.reward for o in r.outcomes] == [-1.0]
    # the goal "done and some tool not broken" is two disjoint cubes
    names = [(sorted(m.atoms[i] for i in p), sorted(m.atoms[i] for i in n)) for p, n in gp.goal]
    assert names == [(["done()"], ["broken(h)"]), (["broken(h)", "done()"], ["broken(s)"])]
    assert gp.goal_reward == 5.0 and gp.metric == "maximize reward"


def test_a_file_may_hold_the_domain_and_the_problem(tmp_path):
    gp = load_ppddl(DATA / "combined.pddl")
    assert optimal_goal_probability(gp.model, ppddl_goal(gp), gp.initial).value == \
        pytest.approx(0.3)
    # two files, the first holding both: the second must not add a second problem
    with pytest.raises(InputError, match="expected exactly one problem definition"):
        load_ppddl(DATA / "combined.pddl", DATA / "boom-fresh.pddl")


def test_errors_name_file_and_line_in_the_new_constructs(tmp_path):
    text = DOMAIN_OK.replace(":precondition (p ?x)",
                             ":precondition\n (exists (?y - nosuchtype) (p ?y))")
    d = write(tmp_path, "dom.pddl", text)
    with pytest.raises(InputError, match=r"dom\.pddl:5: unknown type nosuchtype"):
        read_file(d)
    text = DOMAIN_OK.replace(":effect (q)", ":effect\n (forall (?y) (r ?y))")
    with pytest.raises(InputError, match=r"dom\.pddl:5: unknown predicate r"):
        read_file(write(tmp_path, "dom.pddl", text))
    d = write(tmp_path, "dom.pddl", DOMAIN_OK)
    prob = write(tmp_path, "prob.pddl", "(define (problem x) (:domain d) (:objects o1)\n"
                 " (:init (p o1))\n (:goal (p o2)))\n")
    with pytest.raises(InputError, match=r"prob\.pddl:3: object o2 in the goal is not declared"):
        read_ppddl(d, prob)


def test_problem_errors_name_the_line(tmp_path):
    d = write(tmp_path, "dom.pddl", DOMAIN_OK)
    prob = write(tmp_path, "prob.pddl", "(define (problem x) (:domain d)\n (:objects o1)\n"
                 " (:init (p o1)\n   (p o1 o1))\n (:goal (q)))\n")
    with pytest.raises(InputError, match=r"prob\.pddl:4: p takes 1 arguments, found 2"):
        read_ppddl(d, prob)


def benchmark_problems():
    for dom in sorted(p for p in BENCH.iterdir() if p.is_dir()):
        for prob in sorted(dom.glob("p*.pddl")):
            d = dom / "domain.pddl"
            yield dom.name, ((d, prob) if d.exists() else (prob,))


def test_every_benchmark_domain_is_read_and_grounded():
    domains = set()
    for name, paths in benchmark_problems():
        domain, problem = read_ppddl(*paths)
        assert domain.actions and problem.init, name
        if name in domains:
            continue  # ground the first problem of each domain (the others are larger)
        gp = load_ppddl(*paths)
        assert gp.model.rules and gp.goal, name
        for r in gp.model.rules:
            assert sum(o.p for o in r.outcomes) <= 1.0 + 1e-9
        domains.add(name)
    assert domains == {"blocksworld", "boxworld", "elevators", "exploding-blocks",
                       "rectangle-tireworld", "search-and-rescue", "sysadmin",
                       "tireworld", "triangle-tireworld", "zenotravel"}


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
