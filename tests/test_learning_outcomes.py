"""LearnParameters, InduceOuts and the learner's score against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pbi.learning.data import default_log_likelihood, prepare
from pbi.learning.outcomes import induce_outcomes, learn_parameters, lift_changes
from pbi.learning.score import ActionScorer, Skeleton
from pbi.symbols.experience import Experience
from pbi.symbols.literal import parse_atom, parse_literal
from pbi.symbols.state import State


def test_disjoint_outcomes_get_frequencies():
    cover = np.array([[1, 0], [1, 0], [1, 0], [0, 1], [0, 0]], dtype=bool)
    p, p_noise, ll = learn_parameters(cover, np.ones(5), 1e-10, 0.0)
    assert p == pytest.approx([0.6, 0.2]) and p_noise == pytest.approx(0.2)
    assert ll == pytest.approx(3 * math.log(0.6) + math.log(0.2 + 0.2e-10) + math.log(0.2e-10))


def test_noise_floor_scales_the_outcomes():
    cover = np.array([[1, 0], [0, 1], [0, 1]], dtype=bool)
    p, p_noise, _ = learn_parameters(cover, np.ones(3), 1e-10, 0.01)
    assert p_noise == pytest.approx(0.01)
    assert p == pytest.approx([0.99 / 3, 0.99 * 2 / 3])


def test_overlapping_outcomes_maximise_the_concave_likelihood():
    # rows: covered by a only (weight 2), by b only (1), by both (1); no noise mass needed.
    # L = 2 log a + log b + log(a + b) with a + b = 1 → max at a = 2/3.
    cover = np.array([[1, 0], [0, 1], [1, 1]], dtype=bool)
    p, p_noise, ll = learn_parameters(cover, np.array([2.0, 1.0, 1.0]), 1e-10, 0.0)
    assert p == pytest.approx([2 / 3, 1 / 3], abs=1e-5)
    assert p_noise == pytest.approx(0.0, abs=1e-6)
    assert ll == pytest.approx(2 * math.log(2 / 3) + math.log(1 / 3), abs=1e-6)


def test_noise_prior_counts_as_extra_noise_examples():
    cover = np.array([[1, 0], [1, 0], [1, 0], [0, 1]], dtype=bool)
    p, p_noise, ll = learn_parameters(cover, np.ones(4), 1e-10, 0.0, noise_prior=1.0)
    assert p == pytest.approx([3 / 5, 1 / 5]) and p_noise == pytest.approx(1 / 5)
    assert ll == pytest.approx(3 * math.log(3 / 5 + 0.2e-10) + math.log(1 / 5 + 0.2e-10))


def test_em_with_noise_prior_matches_a_direct_solve():
    from scipy.optimize import minimize

    cover = np.array([[1, 0], [0, 1], [1, 1], [0, 0]], dtype=bool)
    w = np.array([3.0, 1.0, 2.0, 1.0])
    p_min, lam = 1e-3, 0.5

    def neg(x):
        a, b, n = x
        lik = cover.astype(float) @ np.array([a, b]) + n * p_min
        return -(w @ np.log(lik) + lam * np.log(n))

    ref = minimize(neg, [0.4, 0.3, 0.3], method="SLSQP", bounds=[(1e-9, 1)] * 3,
                   constraints=[{"type": "eq", "fun": lambda x: x.sum() - 1}], tol=1e-12)
    p, p_noise, _ = learn_parameters(cover, w, p_min, 0.0, noise_prior=lam)
    assert np.concatenate([p, [p_noise]]) == pytest.approx(ref.x, abs=1e-4)


OBJS = ("a", "b", "c")


def st(*facts: str) -> State:
    return State(OBJS, frozenset(parse_literal(f).atom for f in facts))


def test_lift_changes_over_the_binding():
    ex = prepare([Experience(st("on(a,b)"), parse_atom("grab(a)"), st("inhand(a)"))])[0]
    assert lift_changes(ex, {"X": "a", "Y": "b"}) == {parse_literal("inhand(X)"),
                                                      parse_literal("-on(X,Y)")}
    assert lift_changes(ex, {"X": "a"}) is None


def test_induce_outcomes_frequencies_and_rare_changes_become_noise():
    s = st("on(a,b)")
    exps = [Experience(s, parse_atom("grab(a)"), st("inhand(a)"))] * 6 + \
        [Experience(s, parse_atom("grab(a)"), s)] * 3 + \
        [Experience(s, parse_atom("grab(a)"), st("on(a,b)", "out(c)"))]
    items = [(ex, {"X": "a", "Y": "b"}) for ex in prepare(exps)]
    fit = induce_outcomes(items, alpha=0.5, p_min=1e-10, noise_floor=1e-3, min_support=3)
    outs = {frozenset(map(str, o.changes)): o.p for o in fit.outcomes}
    # out(c) names an unbound object: only noise explains it
    assert outs == {frozenset({"inhand(X)", "-on(X,Y)"}): pytest.approx(0.6),
                    frozenset(): pytest.approx(0.3)}
    assert fit.p_noise == pytest.approx(0.1)
    assert fit.n_explained == 9 and fit.n_literals == 2
    assert sum(o.p for o in fit.outcomes) + fit.p_noise == pytest.approx(1.0, abs=1e-12)


def test_induce_outcomes_merges_outcomes_whose_union_covers_both():
    # e1 adds p(a) while q(a) already holds; e2 adds q(a) while p(a) already holds: the outcome
    # {p(X), q(X)} covers both (its other literal is a no-op), for the same literal count (2)
    # and likelihood 1 instead of 1/2 per example.
    e1 = Experience(st("q(a)"), parse_atom("act(a)"), st("p(a)", "q(a)"))
    e2 = Experience(st("p(a)"), parse_atom("act(a)"), st("p(a)", "q(a)"))
    items = [(ex, {"X": "a"}) for ex in prepare([e1, e2] * 3)]
    fit = induce_outcomes(items, alpha=0.5, p_min=1e-10, noise_floor=1e-3)
    assert [sorted(map(str, o.changes)) for o in fit.outcomes] == [["p(X)", "q(X)"]]
    assert fit.outcomes[0].p == pytest.approx(0.999)


def test_score_is_the_default_likelihood_plus_rule_gains():
    s = st("on(a,b)")
    moved = st("inhand(a)")
    exps = [Experience(s, parse_atom("grab(a)"), moved)] * 4 + \
        [Experience(st("on(a,b)", "on(c,a)"), parse_atom("grab(a)"), st("on(a,b)", "on(c,a)"))]
    q, p_min, alpha = 0.2, 1e-10, 0.5
    sc = ActionScorer(prepare(exps), alpha, p_min, 1e-3, q)
    d_changed = math.log(q * p_min)
    d_same = math.log(1 - q)
    assert default_log_likelihood(True, q, p_min) == pytest.approx(d_changed)
    score0, parts0 = sc.score(())
    assert parts0 == [] and score0 == pytest.approx(4 * d_changed + d_same)
    rule = Skeleton(parse_atom("grab(X)"), (parse_literal("on(X,Y)"), parse_literal("clear(X)")))
    score1, (part,) = sc.score((rule,))
    # the rule covers the four grabs (the fifth has c on a): one outcome with 2 literals,
    # p = 1 - floor, noise floor 1e-3
    assert part.explained == (0, 1, 2, 3)
    expected = 4 * math.log(0.999 + 1e-3 * p_min) + d_same - alpha * (2 + 2)
    assert score1 == pytest.approx(expected)
