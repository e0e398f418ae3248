"""The planner API in one import: the shared types (:mod:`pbi.reasoning.decision`) and the
registry (:mod:`pbi.reasoning.registry`). Nothing is defined here."""

from __future__ import annotations

from pbi.reasoning.decision import (
    OBJECTIVES,
    Decision,
    PlannerSettings,
    already_reached,
    objective_weights,
)
from pbi.reasoning.registry import (
    AGENT_PLANNER,
    DEFAULT_PLANNER,
    PLANNERS,
    make_planner,
    plan_state,
    planner_names,
    with_time_limit,
)

__all__ = [
    "AGENT_PLANNER", "DEFAULT_PLANNER", "OBJECTIVES", "PLANNERS", "Decision", "PlannerSettings",
    "already_reached", "make_planner", "objective_weights", "plan_state", "planner_names",
    "with_time_limit",
]
