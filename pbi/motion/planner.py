"""Planning the paper's motions on the internal model: reach/pre-grasp, then place.

:func:`plan_reach` and :func:`plan_place` build the problem, warm-start it
(:func:`pbi.motion.warm_start.initial_trajectory`), run AICO and assess the result
(:func:`pbi.motion.assessment.assess`); a place plan starts where a reach plan ended, with the
object grasped in the belief (the fingers closed by ``close_rad`` on each proximal and distal
joint, as the tactile grasp would).

Unless given other parameters, the plans run AICO with :data:`PLAN_PARAMETERS`: the parallel
schedule (all task messages at the estimate, then the backward messages, then the beliefs
unrolled forward) started at the damping floor. On the paper scene that is as good a plan as the
sequential schedule's (reach cost 514.8 against 515.0, place 94.8 against 96.1, the same
clearances and final errors) in fewer sweeps (reach 1 against 3, place 5 against 5-6) that
cost less each (every moved slice is linearised once per sweep, no forward messages); see
docs/motion.md. With ``anytime`` settings a reach or place is an anytime plan instead
(:func:`pbi.motion.anytime.plan_anytime`): a short first window to start moving at once, the
rest refined while the robot moves.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from pbi.belief.belief import Belief
from pbi.belief.configuration import Configuration
from pbi.belief.kinematic_model import KinematicModel
from pbi.motion.aico import AicoParameters, AicoResult, solve
from pbi.motion.anytime import AnytimePlan, AnytimeSettings, plan_anytime
from pbi.motion.assessment import PlanReport, assess
from pbi.motion.problems import UPRIGHT_RHO, place_problem, posture_problem, reach_problem
from pbi.motion.trajectory_problem import Problem
from pbi.motion.warm_start import initial_trajectory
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
    #: AICO started over from the problem's second warm start (:func:`_solve_one_shot`)
    restarted: bool = False


def _solve(prob: Problem, params: AicoParameters | None,
           anytime: AnytimeSettings | None = None) -> Plan | AnytimePlan:
    if anytime is not None:
        return plan_anytime(prob, params or PLAN_PARAMETERS, anytime)
    return _solve_one_shot(prob, params)


#: a one-shot plan whose problem names a second warm start (``info["second_warm_start_ik"]``)
#: gives its first one this many sweeps to converge, then starts over from the second
FIRST_START_SWEEPS = 6


def _solve_one_shot(prob: Problem, params: AicoParameters | None) -> Plan:
    """Warm start and AICO; when the problem names a second warm start and AICO has not
    converged from the first within :data:`FIRST_START_SWEEPS`, AICO again from the second
    (the time counts both)."""
    t0 = time.perf_counter()
    p = params or PLAN_PARAMETERS
    second = prob.info.get("second_warm_start_ik")
    first_sweeps = p.max_sweeps if second is None else min(p.max_sweeps, FIRST_START_SWEEPS)
    res = solve(prob, replace(p, max_sweeps=first_sweeps), init=initial_trajectory(prob))
    restarted = second is not None and not res.converged
    if restarted:
        again = replace(prob, info={**prob.info, "warm_start_ik": second})
        res = solve(prob, p, init=initial_trajectory(again))
    elapsed = time.perf_counter() - t0
    return Plan(prob, res, assess(prob, res), elapsed, restarted)


def plan_reach(model: KinematicModel, belief: Belief, q0: np.ndarray, object_id: str,
               T: int = 400, params: AicoParameters | None = None,
               anytime: AnytimeSettings | None = None, end: int = 0,
               upright_rho: float = UPRIGHT_RHO) -> Plan | AnytimePlan:
    """A reach and pre-grasp of ``object_id`` from q0; with ``anytime``, an anytime plan
    (:mod:`pbi.motion.anytime`). ``end``: the end an object lying on its side is held at
    (:func:`~pbi.motion.problems.lying_reach_problem`); ``upright_rho``: the precision of the
    vertical hand of a top grasp."""
    return _solve(reach_problem(model, belief, q0, object_id, T, end=end,
                                upright_rho=upright_rho), params, anytime)


def grasp_posture(q: np.ndarray, close_rad: float = 0.45) -> np.ndarray:
    """The pre-grasp posture with the fingers' joints closed by ``close_rad``."""
    q = np.array(q, float)
    q[ARM_DOF + 1:] += close_rad * np.array([1.0, 0.0, 1.0, 0.0, 1.0, 0.0])
    return q


def plan_place(model: KinematicModel, belief: Belief, q0: np.ndarray, held_id: str,
               onto_id: str, T: int = 400, params: AicoParameters | None = None,
               table_xy: Sequence[float] | None = None,
               anytime: AnytimeSettings | None = None, lay_down: bool = False
               ) -> Plan | AnytimePlan:
    """Place ``held_id`` onto ``onto_id`` (an object, or "t": the table at ``table_xy``); if
    the belief does not hold it yet, it is grasped where it is at q0. With ``anytime``, an
    anytime plan (:mod:`pbi.motion.anytime`); ``lay_down``: an object held across is put down
    on its side (:func:`~pbi.motion.problems.place_problem`)."""
    if belief.held_object != held_id:
        belief.hold(Configuration(model, belief, q0).grasp(held_id))
    return _solve(place_problem(model, belief, q0, held_id, onto_id, T, table_xy=table_xy,
                                lay_down=lay_down), params, anytime)


def plan_posture(model: KinematicModel, belief: Belief, q0: np.ndarray, q_target: np.ndarray,
                 T: int = 200, params: AicoParameters | None = None) -> Plan:
    """A collision-free move of the arm from q0 to the arm posture ``q_target[:7]``."""
    return _solve_one_shot(posture_problem(model, belief, q0, q_target, T), params)
