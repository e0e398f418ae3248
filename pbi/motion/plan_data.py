"""A solved plan's figures as JSON data: what Fig. 3 (start and end postures) and Fig. 4 (cost
against wall time) are drawn from, small enough to go with a motor result into a run's log.

- ``sweep_costs``: ``[wall_s, cost, accepted]`` of every sweep (wall time since the solve
  started), ``start_cost`` / ``start_wall_s`` the warm start's (None without one);
- ``q_start`` / ``q_end``: the robot's 14 joints at the first and last slice of the beliefs;
- ``target``: the problem's target point (the reached object's centre, the place's target), the
  figures' point of view; ``margin_m``: the collision task's margin.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pbi.control.tasks import CollisionCost
from pbi.motion.aico import AicoResult
from pbi.motion.anytime import AnytimePlan
from pbi.motion.planner import Plan
from pbi.robot.description import DOF


def sweep_costs(result: AicoResult) -> list[list]:
    """``[wall_s, cost, accepted]`` of each sweep of an AicoResult."""
    return [[round(s.wall_s, 4), round(s.cost, 6), bool(s.accepted)] for s in result.sweeps]


def plan_figure_data(plan: Plan | AnytimePlan) -> dict[str, Any]:
    """The figure data of a :class:`pbi.motion.planner.Plan` (module docstring)."""
    res, prob = plan.result, plan.problem
    margins = [st.task.margin_m for st in prob.tasks if isinstance(st.task, CollisionCost)]
    target = prob.info.get("target")
    return {"sweep_costs": sweep_costs(res),
            "start_cost": None if res.start_cost is None else round(float(res.start_cost), 6),
            "start_wall_s": None if res.start_wall_s is None else round(res.start_wall_s, 4),
            "q_start": np.round(res.b[0, :DOF], 6).tolist(),
            "q_end": np.round(res.b[-1, :DOF], 6).tolist(),
            "target": None if target is None else [round(float(v), 6) for v in target],
            "margin_m": min(margins) if margins else None}
