"""Parsers and writers of literals, states, rules and experiences (docs/formats.md)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pbi.errors import InputError
from pbi.symbols.experience import (
    Experience,
    append_experience,
    read_experiences,
    write_experiences,
)
from pbi.symbols.literal import (
    Atom,
    Comparison,
    Literal,
    is_variable,
    parse_atom,
    parse_literal,
)
from pbi.symbols.rules import Outcome, Rule, RuleSet, dumps_rules, load_rules, save_rules
from pbi.symbols.state import State, load_state, save_state

FORMATS = Path(__file__).resolve().parent / "data" / "formats"  # example files of docs/formats.md

# -- literals ---------------------------------------------------------------------------------


def test_literal_syntax():
    assert parse_literal("on(a,b)") == Literal(Atom("on", ("a", "b")))
    assert parse_literal(" - on ( X , Y2 ) ") == Literal(Atom("on", ("X", "Y2")), False)
    assert parse_literal("inhandNil()") == Literal(Atom("inhandNil", ()))
    assert parse_literal("size(X) <= -2") == Comparison(Atom("size", ("X",)), "<=", -2)
    assert parse_literal("size(b3)!=2") == Comparison(Atom("size", ("b3",)), "!=", 2)
    assert str(parse_literal("-on( X,b )")) == "-on(X,b)"
    assert str(parse_literal("size(X) > 1")) == "size(X)>1"
    assert is_variable("X") and is_variable("Y2") and not is_variable("a") and \
        not is_variable("3b")
    assert parse_atom("grab(a)") == Atom("grab", ("a",))


@pytest.mark.parametrize("text", ["on(a,b", "on a", "on(a,,b)", "-size(X)<2", "on(_a)",
                                  "size(X)<2.5", "on(a)(b)", "", "size(X)<"])
def test_bad_literals_name_the_place(text):
    with pytest.raises(InputError) as err:
        parse_literal(text, "f.json: context[1]")
    assert str(err.value).startswith("f.json: context[1]: ")


def test_atom_rejects_negation_and_comparison():
    for text in ["-grab(a)", "size(a)=2"]:
        with pytest.raises(InputError, match="expected an atom"):
            parse_atom(text, "x")


def test_comparison_holds_for():
    c = Comparison(Atom("size", ("X",)), "<", 2)
    assert c.holds_for(1) and not c.holds_for(2)
    assert c.substitute({"X": "a"}) == Comparison(Atom("size", ("a",)), "<", 2)


_NAMES = st.from_regex(r"[a-z][A-Za-z0-9_]{0,5}", fullmatch=True)
_TERMS = st.from_regex(r"[A-Za-z0-9][A-Za-z0-9_]{0,3}", fullmatch=True)
_ATOMS = st.builds(Atom, _NAMES, st.lists(_TERMS, max_size=3).map(tuple))
_LITERALS = st.one_of(
    st.builds(Literal, _ATOMS, st.booleans()),
    st.builds(Comparison, _ATOMS, st.sampled_from(["=", "!=", "<", "<=", ">", ">="]),
              st.integers(-1000, 1000)),
)


@given(_LITERALS)
def test_literal_round_trip(lit):
    assert parse_literal(str(lit)) == lit


# -- states -----------------------------------------------------------------------------------

_OBJECTS = st.lists(st.from_regex(r"[a-z0-9][a-z0-9_]{0,3}", fullmatch=True), min_size=1,
                    max_size=5, unique=True)


@st.composite
def states(draw):
    objs = draw(_OBJECTS)
    names = st.sampled_from(["on", "block", "table", "inhand", "p0", "rel_x"])
    facts = set()
    for _ in range(draw(st.integers(0, 8))):
        name = draw(names)
        arity = 0 if name == "p0" else 2 if name in ("on", "rel_x") else 1
        facts.add(Atom(name, tuple(draw(st.sampled_from(objs)) for _ in range(arity))))
    values = {Atom(draw(st.sampled_from(["size", "colour"])), (o,)): draw(st.integers(-5, 5))
              for o in draw(st.lists(st.sampled_from(objs), max_size=3))}
    return State(tuple(objs), frozenset(facts), values)


@given(states())
@settings(max_examples=60)
def test_state_round_trip(s):
    obj = json.loads(json.dumps(s.to_json()))
    assert State.from_json(obj) == s
    assert State.from_json(obj).relations == s.relations


def test_state_file_round_trip_and_paper_example(tmp_path):
    s = load_state(FORMATS / "state_paper.json")
    assert s.objects == ("t", "r1", "r2", "r3", "g1", "g2")
    assert s.value(Atom("size", ("r3",))) == 1 and s.value(Atom("height", ("r1",))) == 2
    assert s.holds(parse_literal("clear(r1)")) and not s.holds(parse_literal("clear(g1)"))
    save_state(s, tmp_path / "s.json")
    assert load_state(tmp_path / "s.json") == s
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.json"]


def test_belief_example_follows_the_contract_and_is_refused_by_name():
    """The belief-state example keeps the rules of docs/formats.md ("Beliefs"); pbi's reader does
    not implement beliefs yet and refuses such a state, naming the fields, rather than reading it
    as an exact state."""
    obj = json.loads((FORMATS / "state_paper_beliefs.json").read_text())
    exact = State.from_json({k: obj[k] for k in ("objects", "facts", "values")})
    objects = set(obj["objects"])
    for text, p in obj["beliefs"].items():
        lit = parse_literal(text)
        assert isinstance(lit, Literal) and lit.positive and lit.atom.is_ground()
        assert set(lit.atom.args) <= objects and lit.atom not in exact.facts
        assert lit.atom.name not in ("clear", "inhandNil", "above", "height")
        assert 0 < p < 1
    assert set(obj["presence"]) <= objects and all(0 < p < 1 for p in obj["presence"].values())
    with pytest.raises(InputError) as err:
        load_state(FORMATS / "state_paper_beliefs.json")
    assert "beliefs" in err.value.message and "presence" in err.value.message


@pytest.mark.parametrize("obj, where, what", [
    ({"objects": ["a"], "facts": ["clear(a)"]}, "s.json: facts[0]", "derived"),
    ({"objects": ["a"], "facts": ["block(a)", "on(a,b)"]}, "s.json: facts[1]", "not in objects"),
    ({"objects": ["a"], "facts": ["-block(a)"]}, "s.json: facts[0]", "positive"),
    ({"objects": ["a"], "facts": ["block(X)"]}, "s.json: facts[0]", "not ground"),
    ({"objects": ["a", "a"], "facts": []}, "s.json: objects[1]", "twice"),
    ({"objects": ["A"], "facts": []}, "s.json: objects[0]", "object name"),
    ({"objects": ["a"], "facts": [], "values": {"size(a)": 1.5}}, "s.json: values['size(a)']",
     "integer"),
    ({"objects": ["a"], "facts": [], "values": {"height(a)": 1}}, "s.json: values['height(a)']",
     "derived"),
    ({"objects": ["a"]}, "s.json", "missing field 'facts'"),
    ({"objects": ["a"], "facts": [], "colour": {}}, "s.json", "unknown field"),
])
def test_bad_states_name_the_field(obj, where, what):
    with pytest.raises(InputError) as err:
        State.from_json(obj, "s.json")
    assert err.value.where == where and what in err.value.message


def test_apply_adds_and_removes():
    s = State(("a", "b"), frozenset({Atom("on", ("a", "b"))}))
    t = s.apply([parse_literal("-on(a,b)"), parse_literal("inhand(a)")])
    assert t.facts == {Atom("inhand", ("a",))}
    assert t.holds(parse_literal("clear(b)")) and not t.holds(parse_literal("inhandNil()"))
    with pytest.raises(ValueError):
        s.apply([parse_literal("clear(a)")])


# -- rules ------------------------------------------------------------------------------------

_VARS = st.sampled_from(["X", "Y", "Z", "W2"])


@st.composite
def rules(draw):
    n_args = draw(st.integers(0, 2))
    args = tuple(["X", "Y"][:n_args])
    action = Atom(draw(_NAMES.filter(lambda n: n not in ("clear", "above", "height",
                                                          "inhandNil"))), args)
    context = []
    for _ in range(draw(st.integers(0, 4))):
        kind = draw(st.integers(0, 3))
        if kind == 0:
            context.append(Comparison(Atom("size", (draw(_VARS),)), draw(st.sampled_from(
                ["=", "!=", "<", "<=", ">", ">="])), draw(st.integers(-3, 3))))
        elif kind == 1:
            context.append(Literal(Atom("clear", (draw(_VARS),)), draw(st.booleans())))
        else:
            context.append(Literal(Atom("on", (draw(_VARS), draw(st.sampled_from(["Z", "t"])))),
                                   draw(st.booleans())))
    known = set(args) | {v for c in context for v in c.variables()} | {"t"}
    terms = sorted(known)
    weights = draw(st.lists(st.integers(0, 100), min_size=1, max_size=4))
    total = sum(weights) or 1
    outcomes = []
    for w in weights[:-1]:
        atoms = {Atom("inhand", (draw(st.sampled_from(terms)),)) for _ in range(draw(
            st.integers(0, 2)))}
        changes = tuple(Literal(a, draw(st.booleans())) for a in sorted(atoms, key=str))
        outcomes.append(Outcome(w / total, changes))
    p_noise = 1.0 - sum(o.p for o in outcomes)
    return Rule(action, tuple(context), tuple(outcomes), max(p_noise, 0.0))


@given(st.lists(rules(), max_size=4), st.floats(0, 1), st.floats(1e-300, 1))
@settings(max_examples=60)
def test_rules_round_trip(rs, p_default, p_min):
    ruleset = RuleSet(tuple(rs), p_default, p_min)
    text = dumps_rules(ruleset)
    assert RuleSet.from_json(json.loads(text)) == ruleset


def test_rules_example_round_trips(tmp_path):
    rs = load_rules(FORMATS / "rules_blocks.json")
    assert rs.rules[0].variables() == ("X", "Y")
    assert rs.rules[1].variables() == ("X", "Y", "T")
    assert rs.rules[1].deictic_references() == ("Y", "T")
    save_rules(rs, tmp_path / "r.json")
    assert load_rules(tmp_path / "r.json") == rs
    obj = json.loads((tmp_path / "r.json").read_text())
    assert list(obj) == ["format", "p_min", "default", "rules"]
    assert obj["rules"][0] == {
        "action": "grab(X)", "context": ["block(X)", "clear(X)", "inhandNil()", "on(X,Y)"],
        "outcomes": [{"p": 0.85, "changes": ["inhand(X)", "-on(X,Y)", "-upright(X)"]},
                     {"p": 0.1, "changes": []}],
        "p_noise": 0.05}


def _rules_file(rule: dict, **top) -> dict:
    obj = {"format": "pbi-rules/1", "p_min": 1e-10, "default": {"p_noise": 0.1},
           "rules": [{"action": "grab(X)", "context": ["clear(X)"],
                      "outcomes": [{"p": 0.9, "changes": ["inhand(X)"]}], "p_noise": 0.1},
                     rule]}
    obj.update(top)
    return obj


GOOD = {"action": "puton(X)", "context": ["inhand(Y)", "size(Y)<3"],
        "outcomes": [{"p": 0.5, "changes": ["on(Y,X)", "-inhand(Y)"]}, {"p": 0.25, "changes": []}],
        "p_noise": 0.25}


@pytest.mark.parametrize("patch, where, what", [
    ({"p_noise": 0.3}, "r.json: rules[1].outcomes", "sum to 1.05"),
    ({"outcomes": [{"p": -0.25, "changes": []}, {"p": 1.0, "changes": []}]},
     "r.json: rules[1].outcomes[0].p", "between 0 and 1"),
    ({"outcomes": [{"p": 0.75, "changes": ["clear(X)"]}]}, "r.json: rules[1].outcomes[0]"
     ".changes[0]", "primitive"),
    ({"outcomes": [{"p": 0.75, "changes": ["size(X)=2"]}]}, "r.json: rules[1].outcomes[0]"
     ".changes[0]", "function values"),
    ({"outcomes": [{"p": 0.75, "changes": ["on(X,Q)"]}]}, "r.json: rules[1].outcomes[0]"
     ".changes[0]", "variable Q"),
    ({"outcomes": [{"p": 0.75, "changes": ["on(X,Y)", "-on(X,Y)"]}]},
     "r.json: rules[1].outcomes[0].changes[1]", "contradicts"),
    ({"context": ["inhand(Y)", "above(Y)"]}, "r.json: rules[1].context[1]", "2 argument"),
    ({"context": ["inhand(Y", "size(Y)<3"]}, "r.json: rules[1].context[0]", "expected a literal"),
    ({"context": ["height(Y)"]}, "r.json: rules[1].context[0]", "function"),
    ({"action": "-puton(X)"}, "r.json: rules[1].action", "expected an atom"),
    ({"action": "puton(X,X)"}, "r.json: rules[1].action", "twice"),
    ({"extra": 1}, "r.json: rules[1]", "unknown field"),
    ({"p_noise": "0.25"}, "r.json: rules[1].p_noise", "number"),
])
def test_bad_rules_name_the_field(tmp_path, patch, where, what):
    rule = dict(GOOD)
    rule.update(patch)
    path = tmp_path / "r.json"
    path.write_text(json.dumps(_rules_file(rule)))
    with pytest.raises(InputError) as err:
        load_rules(path)
    assert err.value.where == str(tmp_path / where), err.value
    assert what in err.value.message


def test_good_rule_is_accepted_and_bad_top_level_named(tmp_path):
    path = tmp_path / "r.json"
    path.write_text(json.dumps(_rules_file(GOOD)))
    assert len(load_rules(path).rules) == 2
    for top, where in [({"format": "pbi-rules/2"}, "format"), ({"p_min": 2}, "p_min"),
                       ({"default": {"p_noise": -1}}, "default.p_noise")]:
        path.write_text(json.dumps(_rules_file(GOOD, **top)))
        with pytest.raises(InputError) as err:
            load_rules(path)
        assert err.value.where == f"{path}: {where}"
    path.write_text('{"format": "pbi-rules/1",\n "p_min": }')
    with pytest.raises(InputError) as err:
        load_rules(path)
    assert err.value.where == f"{path}:2"


# -- experiences ------------------------------------------------------------------------------


def test_experiences_round_trip_and_append(tmp_path):
    exps = list(read_experiences(FORMATS / "experiences_blocks.jsonl"))
    assert [str(e.action) for e in exps] == ["grab(r1)", "puton(r2)", "grab(r3)", "puton(g1)",
                                            "grab(r3)"]
    write_experiences(exps, tmp_path / "e.jsonl")
    append_experience(exps[0], tmp_path / "e.jsonl")
    again = list(read_experiences(tmp_path / "e.jsonl"))
    assert again == exps + exps[:1]


def test_bad_experience_lines_name_file_and_line(tmp_path):
    s = {"objects": ["a"], "facts": ["block(a)"], "values": {}}
    good = json.dumps({"state": s, "action": "grab(a)", "next": s})
    cases = [
        ('{"state": 1', "e.jsonl:3", "not valid JSON"),
        (json.dumps({"state": s, "action": "grab(b)", "next": s}), "e.jsonl:3: action",
         "not an object"),
        (json.dumps({"state": s, "action": "grab(X)", "next": s}), "e.jsonl:3: action",
         "ground"),
        (json.dumps({"state": s, "action": "grab(a)", "next": {"objects": ["a"],
                                                               "facts": ["inhandNil()"]}}),
         "e.jsonl:3: next: facts[0]", "derived"),
        (json.dumps({"state": s, "action": "grab(a)"}), "e.jsonl:3", "missing field 'next'"),
    ]
    for line, where, what in cases:
        path = tmp_path / "e.jsonl"
        path.write_text(good + "\n\n" + line + "\n")
        it = read_experiences(path)
        assert isinstance(next(it), Experience)
        with pytest.raises(InputError) as err:
            next(it)
        assert err.value.where == str(tmp_path / where) and what in err.value.message, err.value
