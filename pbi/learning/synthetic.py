"""Synthetic domains with known NID rules, for testing and benchmarking the learner.

Each domain has a true rule set (with noise outcomes, function comparisons in contexts and
deictic references), a generator of random states that also carry irrelevant predicates and
function values, and a generator of random actions. Transitions are sampled from the true rules
exactly as the likelihood of docs/formats.md reads them: the unique covering rule picks an
outcome with its probability and applies it under its binding; its noise outcome, and the default
rule's, changes one random primitive fact (so the successor is almost never an outcome's).
"""

from __future__ import annotations

import random
from collections.abc import Callable
from dataclasses import dataclass

from pbi.symbols.experience import Experience
from pbi.symbols.likelihood import covering_rule
from pbi.symbols.literal import Atom
from pbi.symbols.rules import Rule, RuleSet
from pbi.symbols.state import State


@dataclass(frozen=True)
class Domain:
    """A synthetic domain: true rules, a random-state and a random-action generator, and the
    primitive predicates (name, arity) that noise may flip."""

    name: str
    rules: RuleSet
    random_state: Callable[[random.Random], State]
    random_action: Callable[[State, random.Random], Atom]
    noise_predicates: tuple[tuple[str, int], ...]


def _rule(action: str, context: list[str], outcomes: list[tuple[float, list[str]]],
          p_noise: float) -> Rule:
    return Rule.from_json({"action": action, "context": context,
                           "outcomes": [{"p": p, "changes": c} for p, c in outcomes],
                           "p_noise": p_noise})


def noise_change(domain: Domain, state: State, rng: random.Random) -> State:
    """Flip one random primitive fact of the domain."""
    name, k = rng.choice(domain.noise_predicates)
    atom = Atom(name, tuple(rng.choice(state.objects) for _ in range(k)))
    facts = state.facts - {atom} if atom in state.facts else state.facts | {atom}
    return State(state.objects, facts, state.values)


def sample_transition(domain: Domain, state: State, action: Atom,
                      rng: random.Random) -> State:
    rs = domain.rules
    cover = covering_rule(rs, state, action)
    if cover is None:
        return noise_change(domain, state, rng) if rng.random() < rs.default_p_noise else state
    rule, binding = cover
    u = rng.random()
    for o in rule.outcomes:
        if u < o.p:
            return state.apply(c.substitute(binding) for c in o.changes)
        u -= o.p
    return noise_change(domain, state, rng)


def sample_experiences(domain: Domain, n: int, seed: int) -> list[Experience]:
    """``n`` transitions from random states and actions, deterministic for ``seed``."""
    rng = random.Random(f"{domain.name}:{seed}")
    out = []
    for _ in range(n):
        s = domain.random_state(rng)
        a = domain.random_action(s, rng)
        out.append(Experience(s, a, sample_transition(domain, s, a, rng)))
    return out


# -- blocks: grab and puton with sizes, a shiny flag and colours that do not matter ----------

BLOCKS_RULES = RuleSet((
    _rule("grab(X)", ["block(X)", "clear(X)", "inhandNil()", "on(X,Y)", "size(X)<=2"],
          [(0.8, ["inhand(X)", "-on(X,Y)"]), (0.15, [])], 0.05),
    _rule("grab(X)", ["block(X)", "clear(X)", "inhandNil()", "on(X,Y)", "size(X)>=3"],
          [(0.3, ["inhand(X)", "-on(X,Y)"]), (0.65, [])], 0.05),
    _rule("puton(X)", ["block(X)", "clear(X)", "inhand(Y)", "table(T)"],
          [(0.7, ["on(Y,X)", "-inhand(Y)"]), (0.2, ["on(Y,T)", "-inhand(Y)"])], 0.1),
    _rule("puton(X)", ["table(X)", "inhand(Y)"], [(0.9, ["on(Y,X)", "-inhand(Y)"])], 0.1),
), 0.02, 1e-10)


def _blocks_state(rng: random.Random) -> State:
    n = rng.randint(3, 5)
    blocks = [f"b{i}" for i in range(1, n + 1)]
    facts = {Atom("table", ("t",))}
    values: dict[Atom, int] = {}
    for b in blocks:
        facts.add(Atom("block", (b,)))
        if rng.random() < 0.5:
            facts.add(Atom("shiny", (b,)))
        values[Atom("size", (b,))] = rng.randint(1, 3)
        values[Atom("colour", (b,))] = rng.randint(1, 3)
    order = blocks[:]
    rng.shuffle(order)
    held = order.pop() if rng.random() < 0.5 else None
    if held is not None:
        facts.add(Atom("inhand", (held,)))
    tops: list[str] = []
    for b in order:
        if tops and rng.random() < 0.5:
            below = rng.choice(tops)
            tops.remove(below)
        else:
            below = "t"
        facts.add(Atom("on", (b, below)))
        tops.append(b)
    return State(tuple(["t", *blocks]), frozenset(facts), values)


def _blocks_action(state: State, rng: random.Random) -> Atom:
    name = "puton" if any(a.name == "inhand" for a in state.facts) and rng.random() < 0.8 \
        else "grab"
    return Atom(name, (rng.choice(state.objects),))


BLOCKS = Domain("blocks", BLOCKS_RULES, _blocks_state, _blocks_action,
                (("on", 2), ("inhand", 1), ("shiny", 1)))


# -- switches: flipping a switch toggles the lamp it is wired to, if the lamp has power -------

SWITCH_RULES = RuleSet((
    _rule("flip(X)", ["switch(X)", "wired(X,A)", "-lit(A)", "power(A)>=1"],
          [(0.9, ["lit(A)"])], 0.1),
    _rule("flip(X)", ["switch(X)", "wired(X,A)", "lit(A)"], [(0.95, ["-lit(A)"])], 0.05),
    _rule("dust(X)", ["lamp(X)"], [(0.6, ["dusty(X)"]), (0.35, [])], 0.05),
), 0.05, 1e-10)


def _switch_state(rng: random.Random) -> State:
    n = rng.randint(2, 4)
    switches = [f"s{i}" for i in range(1, n + 1)]
    lamps = [f"l{i}" for i in range(1, n + 1)]
    facts: set[Atom] = set()
    values: dict[Atom, int] = {}
    perm = lamps[:]
    rng.shuffle(perm)
    for s, lamp in zip(switches, perm, strict=True):
        facts.add(Atom("switch", (s,)))
        facts.add(Atom("wired", (s, lamp)))
        values[Atom("weight", (s,))] = rng.randint(0, 9)
    for lamp in lamps:
        facts.add(Atom("lamp", (lamp,)))
        if rng.random() < 0.5:
            facts.add(Atom("lit", (lamp,)))
        if rng.random() < 0.3:
            facts.add(Atom("dusty", (lamp,)))
        values[Atom("power", (lamp,))] = rng.randint(0, 3)
    return State(tuple(switches + lamps), frozenset(facts), values)


def _switch_action(state: State, rng: random.Random) -> Atom:
    name = "flip" if rng.random() < 0.75 else "dust"
    return Atom(name, (rng.choice(state.objects),))


SWITCHES = Domain("switches", SWITCH_RULES, _switch_state, _switch_action,
                  (("lit", 1), ("dusty", 1), ("wired", 2)))

# -- rooms: a robot moves between rooms joined by doors, if its battery suffices ---------------

ROOM_RULES = RuleSet((
    _rule("move(X,Y)", ["robot(X)", "at(X,A)", "door(A,Y)", "battery(X)>=2"],
          [(0.8, ["at(X,Y)", "-at(X,A)"]), (0.15, [])], 0.05),
    _rule("move(X,Y)", ["robot(X)", "at(X,A)", "door(A,Y)", "battery(X)<=1"],
          [(0.2, ["at(X,Y)", "-at(X,A)"]), (0.75, [])], 0.05),
    _rule("paint(X)", ["room(X)", "-painted(X)"], [(0.7, ["painted(X)"]), (0.25, [])], 0.05),
), 0.03, 1e-10)


def _rooms_state(rng: random.Random) -> State:
    n = rng.randint(3, 5)
    rooms = [f"r{i}" for i in range(1, n + 1)]
    facts = {Atom("robot", ("bot",))}
    values = {Atom("battery", ("bot",)): rng.randint(0, 4)}
    for i, r in enumerate(rooms):
        facts.add(Atom("room", (r,)))
        values[Atom("area", (r,))] = rng.randint(1, 5)
        if rng.random() < 0.4:
            facts.add(Atom("painted", (r,)))
        if i + 1 < n:
            facts.add(Atom("door", (r, rooms[i + 1])))
            facts.add(Atom("door", (rooms[i + 1], r)))
    facts.add(Atom("at", ("bot", rng.choice(rooms))))
    return State(tuple(["bot", *rooms]), frozenset(facts), values)


def _rooms_action(state: State, rng: random.Random) -> Atom:
    rooms = [o for o in state.objects if o != "bot"]
    if rng.random() < 0.7:
        here = min(a.args[1] for a in state.facts if a.name == "at")
        near = sorted(a.args[1] for a in state.facts if a.name == "door" and a.args[0] == here)
        target = rng.choice(near) if near and rng.random() < 0.8 else rng.choice(rooms)
        return Atom("move", ("bot", target))
    return Atom("paint", (rng.choice(rooms),))


ROOMS = Domain("rooms", ROOM_RULES, _rooms_state, _rooms_action,
               (("at", 2), ("painted", 1)))

DOMAINS: dict[str, Domain] = {d.name: d for d in (BLOCKS, SWITCHES, ROOMS)}
