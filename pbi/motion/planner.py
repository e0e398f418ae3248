"""Planning the paper's motions on the internal model: reach/pre-grasp, then place.

:func:`plan_reach` and :func:`plan_place` build the problem, warm-start it
(:func:`pbi.motion.problems.initial_trajectory`), run AICO and assess the result; a place
plan starts where a reach plan ended, with the object grasped in the internal model (the
fingers closed by ``close_rad`` on each proximal and distal joint, as the tactile grasp would).

Unless given other parameters, the plans run AICO with :data:`PLAN_PARAMETERS`: the parallel
schedule (all task messages at the estimate, then the backward messages, then the beliefs
unrolled forward) started at the damping floor. On the paper scene that is as good a plan as the
sequential schedule's (reach cost 514.8 against 515.0, place 94.8 against 96.1, the same
clearances and final errors) in fewer sweeps (reach 1 against 3, place 5 against 5-6) that
cost less each (every moved slice is linearised once per sweep, no forward messages); see
docs/motion.md.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from pbi.belief.internal_model import InternalModel
from pbi.motion.aico import AicoParameters, AicoResult, Problem, solve
from pbi.motion.problems import (
    PlanReport,
    assess,
    initial_trajectory,
    place_problem,
    posture_problem,
    reach_problem,
)
from pbi.robot.description import ARM_DOF

#: the planner's AICO settings (see the module docstring)
PLAN_PARAMETERS = AicoParameters(schedule="parallel", damping=1e3)


@dataclass(frozen=True)
class Plan:
    """A solved problem: ``time_s`` is the planning time (warm start and AICO), without the
    assessment."""

    problem: Problem
    result: AicoResult
    report: PlanReport
    time_s: float


def _solve(prob: Problem, params: AicoParameters | None) -> Plan:
    t0 = time.perf_counter()
    init = initial_trajectory(prob)
    res = solve(prob, params or PLAN_PARAMETERS, init=init)
    elapsed = time.perf_counter() - t0
    return Plan(prob, res, assess(prob, res), elapsed)


def plan_reach(model: InternalModel, q0: np.ndarray, object_id: str, T: int = 400,
               params: AicoParameters | None = None) -> Plan:
    return _solve(reach_problem(model, q0, object_id, T), params)


def grasp_posture(q: np.ndarray, close_rad: float = 0.45) -> np.ndarray:
    """The pre-grasp posture with the fingers' joints closed by ``close_rad``."""
    q = np.array(q, float)
    q[ARM_DOF + 1:] += close_rad * np.array([1.0, 0.0, 1.0, 0.0, 1.0, 0.0])
    return q


def plan_place(model: InternalModel, q0: np.ndarray, held_id: str, onto_id: str,
               T: int = 400, params: AicoParameters | None = None, table_xy=None) -> Plan:
    """Place ``held_id`` (grasped in the model at q0 if it is not held yet) onto ``onto_id``
    (an object, or "t": the table at ``table_xy``)."""
    if model.held_object != held_id:
        model.set_q(q0)
        model.grasp_object(held_id)
    return _solve(place_problem(model, q0, held_id, onto_id, T, table_xy=table_xy), params)


def plan_posture(model: InternalModel, q0: np.ndarray, q_target: np.ndarray, T: int = 200,
                 params: AicoParameters | None = None) -> Plan:
    """A collision-free move of the arm from q0 to the arm posture ``q_target[:7]``."""
    return _solve(posture_problem(model, q0, q_target, T), params)
