"""Reaching a hand-centre target with the typical task set of the paper's controller.

Task set (precisions are pbi's tuning of Eq. 8 with h_rate = 10, tau = 0.01 s; the stiffness
of a position task is about rho tau / h_rate, its damping nu / h_rate, see docs/control.md):

- EFF at a target moving to the goal on a straight line (minimum-jerk profile, 0.25 m/s on
  average), rho = 3e5;
- VEL: all joints to zero velocity, nu = 100 (damping);
- hand posture held at its start, rho = 1e3;
- COL (norm form) to 0 over every collidable pair of the internal model, rho = 1e8, counted
  from 3.5 cm (the 3 cm margin plus a 5 mm band, see :data:`SAFETY_BAND_M`);
- LIM (norm form) to 0, margin 0.1 rad, rho = 1e6 (all joints but the knuckle).

The reach ends when the hand centre is within ``tolerance_m`` of the target and the arm has
come to rest, or after ``timeout_s``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from pbi.belief.belief import Belief
from pbi.belief.configuration import Configuration
from pbi.belief.kinematic_model import KinematicModel
from pbi.control.eq8 import ControlParameters
from pbi.control.runner import Controller, RunLog, run_controller
from pbi.control.tasks import (
    COLLISION_MARGIN_M,
    HAND_JOINT_INDICES,
    CollisionCost,
    EndEffectorPosition,
    JointLimitCost,
    JointVector,
    TaskVariable,
)
from pbi.robot.description import LIMITED_JOINTS
from pbi.robot.interface import CONTROL_PERIOD_S, Robot

#: COL counts pairs from margin + band on, so that neither the step that enters the margin nor
#: the PID's lag behind the reference brings the robot closer than the 3 cm margin itself
SAFETY_BAND_M = 0.005



@dataclass(frozen=True)
class ReachPrecisions:
    eff: float = 3e5
    vel: float = 100.0
    hand: float = 1e3
    col: float = 1e8
    lim: float = 1e6


def reach_tasks(model: KinematicModel, belief: Belief, target: ArrayLike, q: np.ndarray,
                precisions: ReachPrecisions | None = None,
                exclude_objects: tuple[str, ...] = ()) -> list[TaskVariable]:
    """The typical task set: EFF at ``target`` (3,), VEL damping, the hand held at its posture
    in q (14,), COL (``exclude_objects`` left out), LIM."""
    p = precisions or ReachPrecisions()
    pairs = model.collision_pairs(belief.held_object, exclude_objects)
    return [
        EndEffectorPosition(p.eff, target),
        JointVector(nu=p.vel),
        JointVector(HAND_JOINT_INDICES, p.hand, np.asarray(q, float)[list(HAND_JOINT_INDICES)],
                    name="hand"),
        CollisionCost(pairs, COLLISION_MARGIN_M + SAFETY_BAND_M, rho=p.col),
        JointLimitCost(model.limits, rho=p.lim, indices=LIMITED_JOINTS),
    ]


@dataclass(frozen=True)
class ReachResult:
    log: RunLog
    target: np.ndarray
    final_error_m: float
    reached: bool


def min_jerk(s: float) -> float:
    """The minimum-jerk blend 10 s^3 - 15 s^4 + 6 s^5 of s in [0, 1]."""
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


def reach(robot: Robot, model: KinematicModel, belief: Belief, target: ArrayLike,
          timeout_s: float = 3.0, tolerance_m: float = 0.005,
          params: ControlParameters | None = None, precisions: ReachPrecisions | None = None,
          realtime: bool = False, speed_m_s: float = 0.25) -> ReachResult:
    """Drive the hand centre to ``target`` (world, m) with Eq. 8 on ``robot``.

    EFF's target moves from the start to ``target`` along a straight line with a minimum-jerk
    time profile at ``speed_m_s`` on average (at least 0.5 s), so the hand moves no faster
    than the PID can follow closely; COL and LIM act on the way.
    """
    target = np.asarray(target, float)
    measured = Configuration(model, belief, robot.read_joints().q)
    start = measured.site_position("hand_centre")
    duration = max(0.5, float(np.linalg.norm(target - start)) / speed_m_s)
    tasks = reach_tasks(model, belief, start, measured.q, precisions)
    ctl = Controller(model, belief, tasks, params)
    eff = tasks[0]

    def move_target(c: Controller, k: int) -> None:
        eff.set_target(start + min_jerk((k + 1) * CONTROL_PERIOD_S / duration) * (target - start))

    def done(c: Controller, k: int) -> bool:
        if k % 5 or (k + 1) * CONTROL_PERIOD_S < duration:
            return False
        err = np.linalg.norm(target - c.configuration.site_position("hand_centre"))
        return bool(err < tolerance_m and np.abs(c.x[c.phase.n:c.phase.n + 7]).max() < 0.02)

    log = run_controller(robot, ctl, int(round(timeout_s / CONTROL_PERIOD_S)), until=done,
                         realtime=realtime, before_step=move_target)
    measured.update(robot.read_joints().q)
    err = float(np.linalg.norm(target - eff.compute(measured)[0]))
    return ReachResult(log, target, err, err < max(tolerance_m, 0.01))
