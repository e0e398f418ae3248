"""The planners by name, and planning for a relational state.

:data:`PLANNERS` maps each name to the constructor of its planner, ``(settings, seed) ->
planner``; :func:`planner_names` lists them for command lines. Every planner answers
``decide(model, goal, bits)`` (:mod:`pbi.reasoning.decision`); :func:`plan_state` grounds a
rule set over a relational state with the planner's own grounding cache and decides.
"""

from __future__ import annotations

from collections.abc import Callable

from pbi.errors import InputError
from pbi.reasoning.decision import Decision, Planner, PlannerSettings
from pbi.reasoning.goals import Goal, goal_literals
from pbi.reasoning.prada import Prada
from pbi.reasoning.sst import Sst
from pbi.reasoning.uct import Uct
from pbi.symbols.rules import RuleSet
from pbi.symbols.state import State

PlannerFactory = Callable[[PlannerSettings, int], Planner]

PLANNERS: dict[str, PlannerFactory] = {
    "prada": lambda settings, seed: Prada(settings, seed=seed),
    "a-prada": lambda settings, seed: Prada(settings, seed=seed, adaptive=True),
    "uct": lambda settings, seed: Uct(settings, seed=seed),
    "sst": lambda settings, seed: Sst(settings, seed=seed),
}


def planner_names() -> tuple[str, ...]:
    """The registered planner names, in registration order."""
    return tuple(PLANNERS)


def make_planner(name: str, settings: PlannerSettings | None = None, seed: int = 0) -> Planner:
    """The planner called ``name`` (one of :func:`planner_names`) with a seeded random
    generator."""
    factory = PLANNERS.get(name)
    if factory is None:
        raise InputError("planner", f"unknown planner {name!r}; expected one of "
                         f"{', '.join(PLANNERS)}")
    return factory(settings or PlannerSettings(), seed)


def plan_state(planner: Planner, rules: RuleSet, goal: Goal, state: State) -> Decision:
    """Ground ``rules`` over a relational ``state``, compile ``goal`` and decide."""
    model, bits = planner.grounding.ground(rules, state, goal_literals(goal, state))
    return planner.decide(model, planner.grounding.compile_goal(goal, model, state), bits)
