"""Relational abstraction: on / upright / inhand rules against hand-made configurations."""

import math
from pathlib import Path

import numpy as np
import pytest

from pbi.symbols.abstraction import (
    AbstractionParameters,
    ObjectBelief,
    abstract,
    relational_state,
)

FORMATS = Path(__file__).resolve().parent / "data" / "formats"  # example files of docs/formats.md

UP = np.array([0.0, 0.0, 1.0])


def big(oid, x, y, z, axis=UP, colour=1):
    return ObjectBelief(oid, np.array([x, y, z]), np.asarray(axis, float), 0.034, 0.10, 2,
                        colour)


def small(oid, x, y, z, colour=1):
    return ObjectBelief(oid, np.array([x, y, z]), UP, 0.026, 0.075, 1, colour)


def test_pile_gives_on_facts_and_json_form():
    a = big("a", 0.5, 0.0, 0.05)
    b = small("b", 0.505, 0.003, 0.10 + 0.0375 + 0.002, colour=2)  # 2 mm above a's top
    c = big("c", 0.6, 0.2, 0.05, colour=2)
    state = relational_state([a, b, c])
    assert state == {
        "objects": ["t", "a", "b", "c"],
        "facts": ["block(a)", "block(b)", "block(c)", "on(a,t)", "on(b,a)", "on(c,t)",
                  "table(t)", "upright(a)", "upright(b)", "upright(c)"],
        "values": {"colour(a)": 1, "colour(b)": 2, "colour(c)": 2, "size(a)": 2,
                   "size(b)": 1, "size(c)": 2},
    }


def test_on_needs_xy_overlap_below_0_9_times_radii():
    limit = 0.9 * (0.034 + 0.026)
    z = 0.10 + 0.0375
    near = abstract([big("a", 0.5, 0, 0.05), small("b", 0.5 + limit - 1e-4, 0, z)])
    far = abstract([big("a", 0.5, 0, 0.05), small("b", 0.5 + limit + 1e-4, 0, z)])
    assert "on(b,a)" in near.facts
    assert "on(b,a)" not in far.facts and "on(b,t)" not in far.facts  # floating: on nothing


def test_on_needs_a_to_rest_on_b_within_the_gap():
    p = AbstractionParameters(on_gap_m=0.01)
    ok = abstract([big("a", 0.5, 0, 0.05), big("b", 0.5, 0, 0.15 + 0.009)], params=p)
    high = abstract([big("a", 0.5, 0, 0.05), big("b", 0.5, 0, 0.15 + 0.011)], params=p)
    assert "on(b,a)" in ok.facts
    assert "on(b,a)" not in high.facts


def test_upright_threshold_and_tilted_extent():
    tilt = 0.06
    axis = [math.sin(tilt), 0.0, math.cos(tilt)]
    # a tilted cylinder's lowest point: z_c - (h/2 cos + r sin)
    zc = 0.05 * math.cos(tilt) + 0.034 * math.sin(tilt)
    s = abstract([big("a", 0.5, 0, zc, axis=axis)])
    assert "upright(a)" not in s.facts and "on(a,t)" in s.facts
    s = abstract([big("a", 0.5, 0, zc, axis=axis)],
                 params=AbstractionParameters(upright_tilt_rad=0.07))
    assert "upright(a)" in s.facts


def test_inhand_needs_pressure_and_nearest_object():
    a = big("a", 0.5, 0.0, 0.20)  # lifted, between the fingers
    b = big("b", 0.6, 0.2, 0.05)
    tips = np.array([[0.5, 0.03, 0.21], [0.5, -0.03, 0.21], [0.47, 0.0, 0.21]])
    pressed = np.array([0.0, 0.3, 0.0, 0.25, 0.0, 0.2])
    s = abstract([a, b], pressed, tips)
    assert "inhand(a)" in s.facts and "inhand(b)" not in s.facts
    assert not any(f.startswith("on(a,") for f in s.facts)  # a held object is on nothing
    s = abstract([a, b], np.zeros(6), tips)
    assert not any(f.startswith("inhand") for f in s.facts)
    one = np.array([0.0, 0.3, 0.0, 0.0, 0.0, 0.0])  # one pressed array is not a grasp
    assert not any(f.startswith("inhand") for f in abstract([a, b], one, tips).facts)
    far_tips = tips + [0.0, 0.0, 0.3]
    assert not any(f.startswith("inhand") for f in abstract([a, b], pressed, far_tips).facts)


def test_duplicate_or_table_ids_rejected():
    with pytest.raises(ValueError):
        abstract([big("a", 0.5, 0, 0.05), big("a", 0.6, 0, 0.05)])
    with pytest.raises(ValueError):
        abstract([big("t", 0.5, 0, 0.05)])


def test_paper_state_matches_the_example_state():
    import json

    expected = json.loads((FORMATS / "state_paper.json").read_text())
    ids = {"r1": (2, 1), "r2": (2, 1), "r3": (1, 1), "g1": (2, 2), "g2": (2, 2)}
    xy = {"g1": (0.55, -0.24), "r1": (0.55, -0.24), "r2": (0.5, 0.02), "g2": (0.55, 0.26),
          "r3": (0.55, 0.26)}
    z = {"g1": 0.05, "r1": 0.15, "r2": 0.05, "g2": 0.05, "r3": 0.10 + 0.0375}
    objs = []
    for oid in expected["objects"][1:]:
        size, colour = ids[oid]
        r, h = (0.034, 0.10) if size == 2 else (0.026, 0.075)
        objs.append(ObjectBelief(oid, np.array([*xy[oid], z[oid]]), UP, r, h, size, colour))
    state = relational_state(objs)
    assert state["objects"] == expected["objects"]
    assert state["facts"] == sorted(expected["facts"])
    assert state["values"] == expected["values"]
