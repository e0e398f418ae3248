"""Executors: what carries out abstract actions and says what the world looks like afterwards.

An executor has two operations,

    reset(scene) -> State        set up the world of a scene and observe its relational state
    act(action)  -> State        carry out grab(x) / puton(y) and observe the state again

and after each call ``report`` holds a JSON-ready dict of what happened (the motor routine's
result and timings for the simulation executor). Experience collection
(:mod:`pbi.learning.collect`) and the agent loop (:mod:`pbi.agent.loop`) are written against
this protocol only, so that the same code drives

- :class:`~pbi.agent.sim_executor.SimExecutor`: the simulated robot, perception and the motor
  routines grab/puton (the real thing, slow), and
- :class:`SymbolicExecutor`: a relational world whose successors are sampled from a rule set
  (s' ~ P(·|s, a), :func:`pbi.reasoning.simulator.sample_transition`, with its "the pile topples"
  noise model) — fast, for testing the infrastructure and for planning experiments.

The symbolic executor starts from the scene's *nominal* relational state (:func:`scene_state`):
``table(t)``, ``block(x)`` and ``upright(x)`` for every object, ``on`` from the piles, and the
values ``size(x)`` (1 small, 2 big) and ``colour(x)`` (1 red, 2 green).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from pbi.symbols.literal import Atom
from pbi.symbols.rules import RuleSet
from pbi.symbols.state import State
from pbi.world.scene import Scene

TABLE = "t"


class Executor(Protocol):
    """Carries out abstract actions in some world (see the module docstring)."""

    report: dict

    def reset(self, scene: Scene) -> State:
        """Set up ``scene`` and return the observed relational state."""

    def act(self, action: Atom) -> State:
        """Carry out ``action`` and return the observed relational state afterwards."""

    def close(self) -> None:
        """Release what the executor holds (renderers, processes)."""


def scene_state(scene: Scene) -> State:
    """The nominal relational state of a scene file (every object upright, piles as listed)."""
    facts = {Atom("table", (TABLE,))}
    values: dict[Atom, int] = {}
    for o in scene.objects:
        facts.add(Atom("block", (o.id,)))
        facts.add(Atom("upright", (o.id,)))
        values[Atom("size", (o.id,))] = o.size_id
        values[Atom("colour", (o.id,))] = o.colour_id
    for pile in scene.piles:
        below = TABLE
        for oid in pile.objects:
            facts.add(Atom("on", (oid, below)))
            below = oid
    return State((TABLE, *scene.ids), frozenset(facts), values)


class SymbolicExecutor:
    """A relational world: successors sampled from ``rules`` with a seeded generator."""

    def __init__(self, rules: RuleSet, seed: int = 0):
        self.rules = rules
        self.rng = np.random.default_rng(seed)
        self.state: State | None = None
        self.report: dict = {}

    def reset(self, scene: Scene) -> State:
        self.state = scene_state(scene)
        self.report = {"executor": "symbolic"}
        return self.state

    def act(self, action: Atom) -> State:
        from pbi.reasoning.simulator import sample_transition

        if self.state is None:
            raise RuntimeError("act() before reset()")
        before = self.state
        self.state = sample_transition(self.rules, before, action, self.rng)
        self.report = {"executor": "symbolic", "action": str(action),
                       "changed": self.state != before}
        return self.state

    def close(self) -> None:
        self.state = None
