"""The planners by name, and planning for a relational state.

:data:`PLANNERS` maps each name to the constructor of its planner, ``(settings, seed) ->
planner``; :func:`planner_names` lists them for command lines. Every planner answers
``decide(model, goal, bits)`` (:mod:`pbi.reasoning.decision`); :func:`plan_state` grounds a
rule set over a relational state — exact, or with beliefs — with the planner's own grounding
cache and decides, explaining a ``no_plan`` with a diagnosis. This is the API of the agent
and the planner service.
"""

from __future__ import annotations

from collections.abc import Callable, Collection
from dataclasses import replace

from pbi.errors import SettingError
from pbi.reasoning.beliefs import decide_from_belief, with_diagnosis
from pbi.reasoning.decision import Decision, Planner, PlannerSettings
from pbi.reasoning.goals import Goal, goal_literals
from pbi.reasoning.lrtdp import Lrtdp
from pbi.reasoning.prada import Prada
from pbi.reasoning.sst import Sst
from pbi.reasoning.uct import Uct
from pbi.symbols.rules import RuleSet
from pbi.symbols.state import State

PlannerFactory = Callable[[PlannerSettings, int], Planner]

GROWTH = 4  # prada-leaf: the horizon grows up to this many times the horizon


def _prada_leaf(settings: PlannerSettings, seed: int) -> Prada:
    """PRADA with the relaxed-distance leaf value and a growing horizon."""
    grown = replace(settings, leaf_value=True,
                    max_horizon=settings.max_horizon or GROWTH * settings.horizon)
    planner = Prada(grown, seed=seed)
    planner.name = "prada-leaf"
    return planner


PLANNERS: dict[str, PlannerFactory] = {
    "prada": lambda settings, seed: Prada(settings, seed=seed),
    "prada-leaf": _prada_leaf,
    "a-prada": lambda settings, seed: Prada(settings, seed=seed, adaptive=True),
    "uct": lambda settings, seed: Uct(settings, seed=seed),
    "sst": lambda settings, seed: Sst(settings, seed=seed),
    "lrtdp": lambda settings, seed: Lrtdp(settings, seed=seed),
}


# The planner of `pbi plan` and `pbi simulate`: the best of `pbi bench ippc` at the time limit,
# and as good as PRADA on `pbi bench plan` (docs/benchmarks.md, "Planning").
DEFAULT_PLANNER = "lrtdp"
# The agent's planner: PRADA. A run must repeat exactly for its seed, and PRADA's decisions do
# not depend on the machine's speed, where LRTDP's depend on how far it searched in its time.
# (LRTDP no longer alternates between plans on the robot's learned rules, the cut-off pile of
# tests/test_agent_sim.py: it finds the states with an object off the table as traps.)
AGENT_PLANNER = "prada"
SEARCHING = ("uct", "sst", "lrtdp")  # planners that search until a time limit
SEARCH_TIME_LIMIT_S = 0.2  # their seconds per decision unless told otherwise


def default_settings(name: str, **changes: object) -> PlannerSettings:
    """The settings of planner ``name`` in `pbi plan`, `pbi simulate` and the agent: the
    defaults of :class:`PlannerSettings` and ``changes``, with a time limit of
    :data:`SEARCH_TIME_LIMIT_S` per decision for the planners that search until one (unless
    ``changes`` sets ``time_limit_s``)."""
    # changes: PlannerSettings' own fields, which it checks
    return with_time_limit(name, PlannerSettings(**changes))  # type: ignore[arg-type]


def with_time_limit(name: str, settings: PlannerSettings) -> PlannerSettings:
    """``settings``, with :data:`SEARCH_TIME_LIMIT_S` seconds per decision when planner
    ``name`` searches until a time limit and ``settings`` sets none."""
    if name in SEARCHING and settings.time_limit_s is None:
        return replace(settings, time_limit_s=SEARCH_TIME_LIMIT_S)
    return settings


def planner_names() -> tuple[str, ...]:
    """The registered planner names, in registration order."""
    return tuple(PLANNERS)


def make_planner(name: str, settings: PlannerSettings | None = None, seed: int = 0) -> Planner:
    """The planner called ``name`` (one of :func:`planner_names`) with a seeded random
    generator."""
    factory = PLANNERS.get(name)
    if factory is None:
        raise SettingError("planner", f"unknown planner {name!r}; expected one of "
                           f"{', '.join(PLANNERS)}")
    return factory(settings or PlannerSettings(), seed)


def plan_state(planner: Planner, rules: RuleSet, goal: Goal, state: State,
               exclude: Collection[str] = ()) -> Decision:
    """Ground ``rules`` over a relational ``state``, compile ``goal`` and decide; a state with
    beliefs is planned from its marginals (:mod:`pbi.reasoning.beliefs`). No action while the
    goal does not hold comes with a diagnosis. ``exclude`` names ground actions the plan must
    not contain (the agent's actions that the robot cannot carry out here): every planner
    plans in the model without their rules (:meth:`GroundModel.without`)."""
    model, bits = planner.grounding.ground(rules, state, goal_literals(goal, state))
    compiled = planner.grounding.compile_goal(goal, model, state)
    model = model.without(exclude)
    if state.uncertain:
        decision = decide_from_belief(planner, model, compiled, state)
    else:
        decision = planner.decide(model, compiled, bits)
    return with_diagnosis(decision, model, compiled, state, bits)
