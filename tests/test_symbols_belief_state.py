"""Relational beliefs from uncertain poses: upright and on marginals, hidden support (a known
object not seen, or one the robot does not know), inhand from touch, the most probable state."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import norm

from pbi.perception.memory import ObjectTrack
from pbi.robot.objects import ObjectSpec
from pbi.symbols.abstraction import ObjectBelief, relational_state
from pbi.symbols.belief_state import BeliefParameters, belief_state, map_state
from pbi.symbols.state import State

A = ObjectSpec("a", "big", "red", 1, 0.034, 0.10)
B = ObjectSpec("b", "small", "red", 2, 0.026, 0.085)
C = ObjectSpec("c", "big", "green", 3, 0.034, 0.10)
UP = np.array([0.0, 0.0, 1.0])


def track(oid, pos, std=0.002, axis=UP, tilt_std=0.005, presence=1.0, status="seen"):
    return ObjectTrack(oid, status, np.array(pos, float), np.eye(3) * std ** 2,
                       np.asarray(axis, float), tilt_std, presence)


def test_certain_poses_give_the_abstractions_state():
    tracks = {"a": track("a", [0.5, 0.0, 0.085 + 0.05]), "b": track("b", [0.5, 0.0, 0.0425]),
              "c": track("c", [0.6, 0.2, 0.05], std=1e-5)}
    rel = belief_state([A, B, C], tracks)
    assert "beliefs" not in rel.json and "presence" not in rel.json
    exact = relational_state([ObjectBelief(o.id, tracks[o.id].position, UP, o.radius_m,
                                           o.height_m, o.size_id, o.colour_id)
                              for o in (A, B, C)])
    assert rel.json["facts"] == exact["facts"] and rel.json["values"] == exact["values"]
    assert rel.unsupported == () and rel.hypotheses == ()


def test_upright_marginal_is_the_rice_cdf_of_the_tilt():
    tilt = 0.04
    axis = np.array([math.sin(tilt), 0.0, math.cos(tilt)])
    rel = belief_state([A], {"a": track("a", [0.5, 0, 0.05], axis=axis, tilt_std=0.02)})
    # Monte Carlo of |tilt vector| < 0.05 around (0.04, 0) with sigma 0.02 per component
    rng = np.random.default_rng(0)
    v = rng.normal([tilt, 0.0], 0.02, (200_000, 2))
    expected = float(np.mean(np.linalg.norm(v, axis=1) < 0.05))
    assert rel.marginal("upright(a)") == pytest.approx(expected, abs=0.01)


def test_on_marginal_from_the_vertical_uncertainty():
    """a 1.5 cm above b's top with 1 cm of vertical uncertainty: the table is out of the
    question, the hidden-support options are far less likely, so on(a,b) takes the mass."""
    tracks = {"a": track("a", [0.5, 0.0, 0.085 + 0.015 + 0.05], std=0.01),
              "b": track("b", [0.5, 0.0, 0.0425], std=0.001)}
    rel = belief_state([A, B], tracks)
    assert 0.9 < rel.marginal("on(a,b)") <= 1.0
    # beyond the x/y offset disc (0.054 m) by four standard deviations: b hardly carries a,
    # and a support the camera did not see becomes the better explanation
    off = dict(tracks, a=track("a", [0.5 + 0.054 + 0.04, 0.0, 0.135], std=0.01))
    rel = belief_state([A, B], off)
    assert rel.marginal("on(a,b)") < 0.5 and rel.marginal("on(a,h1)") > 0.5


def test_a_pile_whose_lower_object_was_not_seen():
    """a seen 0.1 m above the table over nothing it can see; b (0.085 m) and c (0.1 m) are
    known and not located: c fits the gap, so on(a,c), on(c,t) and upright(c) take most of the
    mass; b does not fit."""
    tracks = {"a": track("a", [0.5, 0.0, 0.10 + 0.05]), "b": ObjectTrack("b", "unseen"),
              "c": ObjectTrack("c", "unseen")}
    rel = belief_state([A, B, C], tracks)
    p = BeliefParameters()
    s = math.sqrt(0.002 ** 2 + (p.abstraction.on_gap_m / 2) ** 2)
    w_c = p.hidden_known_prior * norm.pdf(0.0, scale=s)
    w_b = p.hidden_known_prior * norm.pdf(0.015, scale=s)
    w_u = p.unknown_prior / (0.35 - p.min_hidden_support_m)
    assert rel.marginal("on(a,c)") == pytest.approx(w_c / (w_c + w_b + w_u), abs=2e-3)
    assert rel.marginal("on(c,t)") == pytest.approx(rel.marginal("on(a,c)"), abs=1e-3)
    assert rel.marginal("on(a,b)") < 0.25
    hyp = max(rel.hypotheses, key=lambda h: h.probability)
    assert hyp.objects == ("c",) and hyp.known
    assert hyp.positions[0] == pytest.approx([0.5, 0.0, 0.05])
    assert set(rel.unsupported) >= {"b", "c"}  # neither was seen


def test_a_pile_whose_middle_object_was_not_seen():
    """c (0.1 m) seen on the table, a seen 0.085 m above c's top over it, b (0.085 m) known and
    lost: b fits the gap on c, so on(a,b), on(b,c) and upright(b) take the mass (the weights
    by hand: the hidden b on c against an unknown support on c; on the table nothing can stand
    under a, c is in the way), and the hypothesis stands on c."""
    top_c = 0.10
    tracks = {"c": track("c", [0.5, 0.0, 0.05]), "a": track("a", [0.5, 0.0, top_c + 0.085 + 0.05]),
              "b": ObjectTrack("b", "lost")}
    rel = belief_state([A, B, C], tracks)
    p = BeliefParameters()
    s = math.sqrt(2 * 0.002 ** 2 + (p.abstraction.on_gap_m / 2) ** 2)
    w_b = p.hidden_known_prior * norm.pdf(0.0, scale=s)
    w_u = p.unknown_prior / (0.35 - top_c - p.min_hidden_support_m)
    assert rel.marginal("on(a,b)") == pytest.approx(w_b / (w_b + w_u), abs=2e-3)
    assert rel.marginal("on(b,c)") == pytest.approx(rel.marginal("on(a,b)"), abs=1e-3)
    assert rel.marginal("on(b,t)") < 1e-3 and rel.marginal("on(a,c)") < 1e-3
    assert rel.marginal("upright(b)") > 0.95
    hyp = max(rel.hypotheses, key=lambda h: h.probability)
    assert hyp.objects == ("b",) and hyp.known and hyp.base == "c"
    assert hyp.positions[0] == pytest.approx([0.5, 0.0, top_c + 0.0425])
    # nothing known to fill the gap: a hypothesised object on c
    rel = belief_state([A, C], {k: tracks[k] for k in ("a", "c")})
    assert rel.marginal("on(a,h1)") > 0.98 and rel.marginal("on(h1,c)") > 0.98
    assert rel.marginal("on(h1,t)") < 1e-3
    # c off to the side of a: a pile of its own below a, on the table
    aside = dict(tracks, c=track("c", [0.7, 0.0, 0.05]))
    rel = belief_state([A, B, C], aside)
    assert rel.marginal("on(b,c)") < 1e-3 and rel.marginal("on(a,h1)") > 0.9


def test_unknown_support_is_a_hypothesised_object_with_presence():
    rel = belief_state([A], {"a": track("a", [0.5, 0.0, 0.20 + 0.05])})
    assert "h1" in rel.json["objects"]
    assert rel.marginal("on(a,h1)") > 0.98 and rel.marginal("on(h1,t)") > 0.98
    assert "size(h1)" not in rel.json["values"] and "colour(h1)" not in rel.json["values"]
    assert rel.unsupported == ("h1",)
    # a doubtful detection of a makes the support doubtful too
    rel = belief_state([A], {"a": track("a", [0.5, 0.0, 0.25], presence=0.7)})
    assert rel.json["presence"]["h1"] == pytest.approx(0.7, abs=1e-3)
    assert rel.json["beliefs"]["block(h1)"] == pytest.approx(0.7, abs=1e-3)
    most = map_state(rel.json)
    assert "h1" in most["objects"] and "on(a,h1)" in most["facts"]
    rel = belief_state([A], {"a": track("a", [0.5, 0.0, 0.25], presence=0.3)})
    most = map_state(rel.json)
    assert "h1" not in most["objects"] and not any("h1" in f for f in most["facts"])
    State.from_json(most)  # a valid state


def test_inhand_from_touch():
    held = {"a": track("a", [0.4, 0.0, 0.3], status="held")}
    two = np.array([0.0, 0.3, 0.0, 0.3, 0.0, 0.0])
    one = np.array([0.0, 0.3, 0.0, 0.0, 0.0, 0.0])
    assert belief_state([A], held, "a", two).marginal("inhand(a)") == 1.0
    assert belief_state([A], held, "a", one).marginal("inhand(a)") == pytest.approx(0.5)
    assert belief_state([A], held, "a", np.zeros(6)).marginal("inhand(a)") == 0.0
    assert not any(f.startswith("on(a") for f in belief_state([A], held, "a", two).json["facts"])


PRIMITIVE = {"table", "block", "on", "inhand", "upright", "out"}


def _check_formats_belief_state(obj: dict) -> None:
    """What formats.md ("Beliefs in a state") asks of a state with beliefs."""
    objects = obj["objects"]
    assert len(set(objects)) == len(objects) and objects[0] == "t"
    facts, beliefs, presence = set(obj["facts"]), obj.get("beliefs", {}), obj.get("presence", {})
    assert not facts & set(beliefs)
    for lit, p in beliefs.items():
        assert 0.0 < p < 1.0 and not lit.startswith("-")
        name, args = lit[:lit.index("(")], lit[lit.index("(") + 1:-1].split(",")
        assert name in PRIMITIVE and all(a in objects for a in args)
    for o, p in presence.items():
        assert o in objects and 0.0 < p < 1.0
    State.from_json({k: obj[k] for k in ("objects", "facts", "values")})  # the exact part
    State.from_json(map_state(obj))
    if not beliefs and not presence:
        assert set(obj) == {"objects", "facts", "values"}


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["seen", "remembered", "unseen", "lost", "placed"]),
                          st.floats(0.4, 0.6), st.floats(-0.1, 0.1), st.floats(0.0, 0.3),
                          st.floats(1e-3, 0.03), st.floats(0.3, 1.0)),
                min_size=1, max_size=4),
       st.booleans())
def test_written_beliefs_follow_the_formats_contract(objs, hold):
    specs = [ObjectSpec(f"o{k}", "big" if k % 2 else "small", "red" if k < 2 else "green", k,
                        0.034 if k % 2 else 0.026, 0.10 if k % 2 else 0.085)
             for k in range(len(objs))]
    tracks = {}
    for s, (status, x, y, z, std, pres) in zip(specs, objs, strict=True):
        if status in ("unseen", "lost"):
            tracks[s.id] = ObjectTrack(s.id, status)
        else:
            tracks[s.id] = track(s.id, [x, y, z + s.height_m / 2], std=std, presence=pres,
                                 status=status)
    held = specs[0].id if hold else None
    rel = belief_state(specs, tracks, held, np.array([0.0, 0.3, 0.0, 0.3, 0.0, 0.0]))
    _check_formats_belief_state(rel.json)
