"""The symbolic simulator: closed-loop episodes of a planner in a world whose dynamics are
sampled from a rule set (or a PPDDL problem).

Relational world (``run_episode``): at each step the planner decides on the current state (it
grounds the rules afresh, so replanning after every action is built in), and the action's
successor is drawn by the rules' semantics (shared/formats.md): the unique covering rule with
its binding (:func:`pbi.symbols.likelihood.covering_rule`) picks outcome o with probability p_o,
or its noise outcome with probability p_noise; with no unique covering rule, the default rule
changes nothing with probability 1 − p_noise(default) and is noise otherwise.

Noise model (what "anything may happen" does in this world): *the pile topples*. The pile that
holds the action's argument (the objects above it and below it down to the object resting on a
table) falls apart: every object of it that was not resting on a table now lies on the table
(``on(x,t)`` for the first table t, ``¬upright(x)``), and an object in hand drops onto the table
the same way. When the argument is in no pile (a table, or an object in hand) only the object in
hand falls. A state with no ``table`` object, or a domain without ``on``, is left unchanged.

PPDDL world (``run_ppddl_episode``): successors are drawn from the ground model's outcome
distribution (PPDDL has no noise outcome); the episode's reward adds up the reward effects and
the goal reward.

An episode succeeds when the goal holds; it ends at success, when the planner returns no action,
or after ``max_steps`` actions.
"""

from __future__ import annotations

import logging
import statistics
import time
from dataclasses import dataclass

import numpy as np

from pbi.reasoning.decision import Planner
from pbi.reasoning.goals import Goal, GroundGoal
from pbi.reasoning.ppddl import GroundProblem
from pbi.reasoning.registry import plan_state
from pbi.symbols.likelihood import covering_rule
from pbi.symbols.literal import Atom, parse_atom
from pbi.symbols.rules import RuleSet
from pbi.symbols.state import State

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class EpisodeResult:
    """One episode: whether the goal held at its end, its actions, the seconds of each
    decision, and (PPDDL) the reward earned."""

    success: bool
    steps: int
    decision_s: tuple[float, ...]
    actions: tuple[str, ...]
    reward: float = 0.0


def topple(state: State, action: Atom) -> State:
    """The noise outcome: the pile holding the action's argument topples (see module doc)."""
    tables = sorted(a.args[0] for a in state.facts if a.name == "table" and len(a.args) == 1)
    if not tables:
        return state
    t = tables[0]
    table_set = set(tables)
    below: dict[str, str] = {}
    above: dict[str, str] = {}
    for a in state.facts:
        if a.name == "on" and len(a.args) == 2:
            below[a.args[0]] = a.args[1]
            above[a.args[1]] = a.args[0]
    fallen: set[str] = {a.args[0] for a in state.facts if a.name == "inhand" and len(a.args) == 1}
    arg = action.args[0] if action.args else None
    if arg is not None and arg not in table_set and (arg in below or arg in above):
        pile = {arg}
        x = arg
        while x in below and below[x] not in table_set:
            x = below[x]
            pile.add(x)
        x = arg
        while x in above:
            x = above[x]
            pile.add(x)
        fallen |= {x for x in pile if below.get(x) not in table_set}
    if not fallen:
        return state
    facts = set(state.facts)
    for x in fallen:
        facts = {a for a in facts if not (a.args[:1] == (x,) and a.name in ("on", "inhand",
                                                                              "upright"))}
        facts.add(Atom("on", (x, t)))
    return State(state.objects, frozenset(facts), state.values)


def sample_transition(rules: RuleSet, state: State, action: Atom,
                      rng: np.random.Generator) -> State:
    """s' ~ P(·|s, a) of the rule set, with the topple noise model."""
    cover = covering_rule(rules, state, action)
    if cover is None:
        if rng.random() < rules.default_p_noise:
            return topple(state, action)
        return state
    rule, binding = cover
    u = rng.random()
    acc = 0.0
    for o in rule.outcomes:
        acc += o.p
        if u < acc:
            return state.apply(c.substitute(binding) for c in o.changes)
    return topple(state, action)


def sample_world(state: State, rng: np.random.Generator) -> State:
    """An exact state drawn from a belief state: each object of ``presence`` exists with its
    probability (the others are removed with every literal and value that names them), then
    each belief atom of existing objects holds with its probability given that they exist
    (its marginal over the product of their presences, at most 1)."""
    gone = {x for x, p in sorted(state.presence.items()) if rng.random() >= p}

    def kept(a: Atom) -> bool:
        return not any(x in gone for x in a.args)

    facts = {a for a in state.facts if kept(a)}
    for a, p in sorted(state.beliefs.items(), key=lambda kv: str(kv[0])):
        if not kept(a):
            continue
        present = 1.0
        for x in set(a.args):
            present *= state.presence.get(x, 1.0)
        if rng.random() < min(1.0, p / present):
            facts.add(a)
    values = {t: v for t, v in state.values.items() if kept(t)}
    return State(tuple(o for o in state.objects if o not in gone), frozenset(facts), values)


def run_episode(planner: Planner, rules: RuleSet, goal: Goal, state: State,
                rng: np.random.Generator, max_steps: int) -> EpisodeResult:
    """One closed-loop episode in the relational world. A ``state`` with beliefs is what the
    planner believes at the start: the world's true state is drawn from it
    (:func:`sample_world`), the first decision is made from the belief, and later ones from
    the states the world then shows."""
    times: list[float] = []
    actions: list[str] = []
    believed = state if state.uncertain else None
    if believed is not None:
        state = sample_world(believed, rng)
    for _ in range(max_steps):
        if goal.satisfied(state):
            return EpisodeResult(True, len(actions), tuple(times), tuple(actions))
        t0 = time.perf_counter()
        decision = plan_state(planner, rules, goal, believed or state)
        believed = None
        times.append(time.perf_counter() - t0)
        if decision.action is None:
            break
        actions.append(decision.action)
        action = parse_atom(decision.action, "action")
        if any(x not in state.objects for x in action.args):
            continue  # the action names an object that is not there: nothing happens
        state = sample_transition(rules, state, action, rng)
    return EpisodeResult(goal.satisfied(state), len(actions), tuple(times), tuple(actions))


def run_ppddl_episode(planner: Planner, problem: GroundProblem, goal: GroundGoal,
                      rng: np.random.Generator, max_steps: int) -> EpisodeResult:
    """One closed-loop episode on a grounded PPDDL problem. Its reward is the sum over the
    steps of E[r | s, a, s'] (the reward effects of the outcomes that lead to the successor
    drawn) plus the goal reward when the goal is reached."""
    model = problem.model
    bits = problem.initial
    times: list[float] = []
    actions: list[str] = []
    reward = 0.0
    for _ in range(max_steps):
        if goal.satisfied(model, bits):
            break
        t0 = time.perf_counter()
        decision = planner.decide(model, goal, bits)
        times.append(time.perf_counter() - t0)
        if decision.action is None:
            break
        actions.append(decision.action)
        a = model.action_index(decision.action)
        if a is None:
            raise ValueError(f"the planner chose {decision.action!r}, not an action of the model")
        nxt = model.sample(bits, a, rng)
        reward += model.reward(bits, a, nxt)
        bits = nxt
    success = goal.satisfied(model, bits)
    if success and problem.goal_reward is not None:
        reward += problem.goal_reward
    return EpisodeResult(success, len(actions), tuple(times), tuple(actions), reward)


def summarise(results: list[EpisodeResult]) -> dict:
    """The figures of a batch of episodes."""
    times = [t for r in results for t in r.decision_s]
    n = len(results)
    wins = [r for r in results if r.success]
    return {
        "episodes": n,
        "success_rate": len(wins) / n if n else 0.0,
        "steps_mean": statistics.fmean(r.steps for r in results) if n else 0.0,
        "steps_mean_success": statistics.fmean(r.steps for r in wins) if wins else None,
        "decisions": len(times),
        "decision_s_median": statistics.median(times) if times else 0.0,
        "decision_s_mean": statistics.fmean(times) if times else 0.0,
        "decision_s_max": max(times) if times else 0.0,
    }


def random_blocks_state(n_objects: int, rng: np.random.Generator, n_colours: int = 2,
                        max_piles: int | None = None) -> State:
    """A random blocks-world state: a table ``t`` and ``n_objects`` upright blocks of random
    colour (1..n_colours, every colour used when n_objects allows) and size (1 or 2), stacked
    into random piles on the table."""
    names = [f"b{i}" for i in range(1, n_objects + 1)]
    colours = [int(c) for c in rng.integers(1, n_colours + 1, size=n_objects)]
    for c in range(1, min(n_colours, n_objects) + 1):
        if c not in colours:
            colours[int(rng.integers(n_objects))] = c
    order = [names[i] for i in rng.permutation(n_objects)]
    k = int(rng.integers(1, (max_piles or n_objects) + 1))
    cuts = sorted(int(x) for x in rng.choice(np.arange(1, n_objects), size=min(k, n_objects) - 1,
                                              replace=False)) if n_objects > 1 else []
    piles = np.split(np.array(order), cuts)
    facts = {Atom("table", ("t",))}
    for b in names:
        facts.add(Atom("block", (b,)))
        facts.add(Atom("upright", (b,)))
    for pile in piles:
        below = "t"
        for b in pile:
            facts.add(Atom("on", (str(b), below)))
            below = str(b)
    values = {}
    for b, c in zip(names, colours, strict=True):
        values[Atom("colour", (b,))] = c
        values[Atom("size", (b,))] = int(rng.integers(1, 3))
    return State(("t", *names), frozenset(facts), values)
