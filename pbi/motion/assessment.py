"""How good a solved plan is, measured on the internal model along its beliefs.

:func:`assess` reports the goal's final error, the smallest clearance over the collision pairs
along the trajectory (without the pairs a motion is meant to touch: a reach's target object, a
place's held object against its support while it lifts off and where it is set down, and the
pairs already inside the margin at the start during the lift), a held object's largest tilt
and a place's largest sideways offset during its descent; a plan that AICO did not converge
on may still be usable when these are within their tolerances (:attr:`PlanReport.usable`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from pbi.belief.configuration import Configuration
from pbi.belief.distances import CollisionPairs
from pbi.control.tasks import COLLISION_MARGIN_M, CollisionCost
from pbi.motion.problems import PLACE_DESCENT_AT, PLACE_LIFT_AT, support_geom
from pbi.motion.trajectory_problem import Problem
from pbi.robot.description import DOF

#: how far (horizontally) from right above its place the object may be during the descent
DESCENT_TOLERANCE_M = 0.02
#: a plan reaches its goal within this, and keeps the collision margin less this slack
GOAL_TOLERANCE_M = 0.01
MARGIN_SLACK_M = 0.005


@dataclass(frozen=True)
class PlanReport:
    """How good a solved plan is, measured on the internal model along the beliefs.

    ``final_error_m``: the goal task's position error at T (EFF for a reach, the held object's
    centre for a place); ``min_clearance_m``: the smallest distance over all collision pairs
    along the trajectory, excluding the reach's target object, for a place the held object's
    pairs with its support at the start (while lifting off) and at the end (where it is set
    down), and during the first quarter the pairs already inside the margin at the start (each
    distance as the check counts it: the fingers' pairs with the table and the base column
    with their allowance, :data:`~pbi.belief.kinematic_model.FIXED_GEOMETRY_ALLOWANCE_M`);
    ``max_tilt_rad``: the held object's largest tilt (place only, else 0);
    ``descent_offset_m``: a place's largest horizontal offset of the object from right above its
    place during the descent (else 0); ``closest``: the names of the two geoms of the pair at
    ``min_clearance_m`` (empty when no pair came within 0.2 m);
    ``converged`` and ``reason``: AICO's convergence and the checks of :func:`assess`.
    """
    converged: bool
    reason: str
    final_error_m: float
    min_clearance_m: float
    max_tilt_rad: float
    descent_offset_m: float = 0.0
    closest: tuple[str, ...] = ()

    @property
    def keeps_margin(self) -> bool:
        """Whether every pair kept the collision margin, less 5 mm of slack."""
        return self.min_clearance_m >= COLLISION_MARGIN_M - MARGIN_SLACK_M

    @property
    def usable(self) -> bool:
        """Whether the plan can be executed: converged, or it reaches its goal within 1 cm,
        keeps the margin (less 5 mm of slack) and (a place) lowers the object vertically even
        though AICO used all its sweeps before its change fell below tolerance."""
        return self.converged or (self.final_error_m <= GOAL_TOLERANCE_M and self.keeps_margin
                                  and self.descent_offset_m <= DESCENT_TOLERANCE_M)


class SolvedPath(Protocol):
    """What :func:`assess` reads of a solve (an :class:`~pbi.motion.aico.AicoResult`, or
    another solver's path): the beliefs ``b`` (T+1, 2n), whether it converged and why it
    stopped."""

    @property
    def b(self) -> np.ndarray: ...

    @property
    def converged(self) -> bool: ...

    @property
    def stop_reason(self) -> str: ...


def assess(problem: Problem, result: SolvedPath, tolerance_m: float = GOAL_TOLERANCE_M,
           margin_slack_m: float = MARGIN_SLACK_M) -> PlanReport:
    """Check a solved plan: converged, goal reached within ``tolerance_m``, no pair closer
    than the margin minus ``margin_slack_m``, and for a place, the object within
    :data:`DESCENT_TOLERANCE_M` of right above its place all through the descent; otherwise
    ``converged`` is false with a reason."""
    model, belief = problem.model, problem.belief
    T = problem.T
    b = result.b
    goal = problem.info["goal_task"]
    c = Configuration(model, belief, b[T, :DOF])
    err = float(np.linalg.norm(goal.target - goal.compute(c)[0]))
    held = belief.held_object
    pairs = model.collision_pairs(held)
    lift, land = int(PLACE_LIFT_AT * T), int(PLACE_DESCENT_AT * T)
    if "support" in problem.info:
        assert held is not None  # a place problem's belief holds the object (place_problem)
        gh = model.object_geom(held)
        gs = support_geom(model, problem.info["start_support"])
        ge = support_geom(model, problem.info["support"])
        steady = [p for p in pairs if set(p) != {gh, gs} and set(p) != {gh, ge}]

        def extra_at(t: int) -> tuple[tuple[int, int], ...]:
            if gs == ge:  # lifted off and set down on the same support (the table)
                return ((gh, gs),) if lift < t < land else ()
            return (((gh, gs),) if t > lift else ()) + (((gh, ge),) if t < land else ())
    else:  # a reach excludes its target object; a posture move counts every pair
        g = model.object_geom(problem.info["object"]) if "object" in problem.info else None
        steady = [p for p in pairs if g not in p]
        extra_at = lambda t: ()  # noqa: E731
    margin = min(st.task.margin_m for st in problem.tasks if isinstance(st.task, CollisionCost))
    # pairs already inside the margin at the start (a grasp's fingers near the table) are the
    # start's, not the plan's: they count once the lift is over
    c.update(b[0, :DOF])
    start_contacts = {frozenset(p.geoms)
                      for p in c.proximities(pairs, margin, with_jacobians=False)}
    counted: dict[tuple, CollisionPairs] = {}  # the pairs counted at a slice, by what decides them

    def pairs_at(t: int) -> CollisionPairs:
        key = (extra_at(t), t <= lift and bool(start_contacts))
        if key not in counted:
            now = steady + list(key[0])
            if key[1]:
                now = [p for p in now if frozenset(p) not in start_contacts]
            counted[key] = model.pairs(now, allowance=True)
        return counted[key]

    closest = []  # per slice: (the smallest distance, the position of its pair, the pairs)
    tilt = 0.0
    sideways = 0.0  # a place's largest horizontal offset from its place during the descent
    descent = land if "support" in problem.info else T + 1
    for t in range(T + 1):
        c.update(b[t, :DOF])
        if t >= descent:
            sideways = max(sideways, float(np.hypot(*(goal.compute(c)[0] - goal.target)[:2])))
        now = pairs_at(t)
        closest.append((*c.closest(now, 0.2), now))
        if held is not None:
            _, R = c.object_pose(held)
            tilt = max(tilt, float(np.arccos(np.clip(R[2, 2], -1.0, 1.0))))
    clearance, k, now = min(closest, key=lambda x: x[0])
    names = () if k is None else tuple(model.geom_name(int(g)) for g in now.index[k])
    reasons = []
    if not result.converged:
        reasons.append(f"AICO stopped: {result.stop_reason}")
    if err > tolerance_m:
        reasons.append(f"target not reached: final error {err:.3f} m")
    if clearance < margin - margin_slack_m:
        reasons.append(f"margin violated: clearance {clearance:.3f} m < {margin:.3f} m")
    if sideways > DESCENT_TOLERANCE_M:
        reasons.append(f"not lowered vertically: {sideways:.3f} m sideways during the descent")
    ok = not reasons
    return PlanReport(ok, "converged" if ok else "; ".join(reasons), err, float(clearance), tilt,
                      sideways, names)
