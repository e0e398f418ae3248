"""Executors: what carries out abstract actions and says what the world looks like afterwards.

An executor has two operations,

    reset(world) -> State        set up a world and observe its relational state
    act(action)  -> State        carry out grab(x) / puton(y) and observe the state again

and after each call ``report`` holds a JSON-ready dict of what happened (the motor routine's
result and timings for a robot). What a *world* is, is the executor's business: a relational
state for :class:`SymbolicExecutor`, a scene file for the simulation harness's executors
(:mod:`pbi.sim.executor`). Experience collection (:mod:`pbi.sim.collect`) and the agent loop
(:mod:`pbi.agent.loop`) are written against this protocol only, so that the same code drives

- the robot (:class:`~pbi.agent.robot_executor.RobotExecutor`: perception and the motor
  routines grab/puton; in simulation :class:`~pbi.sim.executor.SimExecutor`), and
- :class:`SymbolicExecutor`: a relational world whose successors are sampled from a rule set
  (s' ~ P(·|s, a), :func:`pbi.reasoning.simulator.sample_transition`, with its "the pile topples"
  noise model) — fast, for testing the infrastructure and for planning experiments.
"""

from __future__ import annotations

from typing import Protocol, TypeVar

import numpy as np

from pbi.reasoning.simulator import sample_transition
from pbi.symbols.literal import Atom
from pbi.symbols.rules import RuleSet
from pbi.symbols.state import State

W = TypeVar("W", contravariant=True)


class Executor(Protocol[W]):
    """Carries out abstract actions in some world (see the module docstring)."""

    @property
    def report(self) -> dict:
        """What the last reset, act (or look) did."""
        ...

    def reset(self, world: W) -> State:
        """Set up ``world`` and return the observed relational state."""
    def act(self, action: Atom) -> State:
        """Carry out ``action`` and return the observed relational state afterwards."""

    def close(self) -> None:
        """Release what the executor holds (renderers, processes)."""
class SymbolicExecutor:
    """A relational world: successors sampled from ``rules`` with a seeded generator."""

    def __init__(self, rules: RuleSet, seed: int = 0) -> None:
        self.rules = rules
        self.rng = np.random.default_rng(seed)
        self.state: State | None = None
        self.report: dict = {}

    def reset(self, world: State) -> State:
        self.state = world
        self.report = {"executor": "symbolic"}
        return self.state

    def act(self, action: Atom) -> State:
        if self.state is None:
            raise RuntimeError("act() before reset()")
        before = self.state
        self.state = sample_transition(self.rules, before, action, self.rng)
        self.report = {"executor": "symbolic", "action": str(action),
                       "changed": self.state != before}
        return self.state

    def close(self) -> None:
        self.state = None
