"""AICO's warm start: a joint path through inverse-kinematics waypoints of a problem's goal.

The waypoints solve the tasks conditioned at the final slice (COL and LIM included, LIM weighted
:data:`WARM_START_LIMIT_GAIN` times more), for the final slice and for the approach and lift
postures a problem names (:func:`initial_trajectory`), by one of two inverse kinematics:

- :func:`_ik_eq8`: Eq. 8 iterated with every joint velocity damped, the controller's motion
  toward the tasks, which ends where it comes to rest;
- :func:`_ik_gauss_newton`: damped Gauss-Newton on
  sum_i rho_i |y*_i - phi_i(q)|^2 + mu |q - q_start|^2 (mu = :data:`IK_REGULARISER`), each step
  (sum_i rho_i J_i^T J_i + mu I) dq = sum_i rho_i J_i^T e_i - mu (q - q_start), scaled down to
  at most :data:`IK_MAX_STEP_RAD` per joint;
- :func:`_ik_levenberg_marquardt`: the same steps with the pull toward q_start left out,
  (sum_i rho_i J_i^T J_i + mu I) dq = sum_i rho_i J_i^T e_i: mu damps each step only, so the
  iteration ends at a minimum of the tasks' cost itself, where Gauss-Newton's ends short of it,
  toward q_start.

:func:`_through` joins the waypoints by C1 cubic segments whose velocities follow the model's
dynamics. Both inverse kinematics run on a configuration of their own.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence

import numpy as np

from pbi.belief.configuration import Configuration
from pbi.control.eq8 import PhaseSpace, eq8_step
from pbi.control.tasks import HAND_JOINT_INDICES, JointLimitCost, JointVector, TaskVariable
from pbi.motion.trajectory_problem import Problem
from pbi.robot.description import DOF

#: the warm start's inverse kinematics weighs LIM this much more than the plan does: a waypoint
#: pressed against a joint limit (the place's wrist, carrying the object) costs the first sweeps
#: most of their work to repair (paper-scene place: 18 sweeps with the plan's LIM, 5 with 100x)
WARM_START_LIMIT_GAIN = 100.0
#: the inverse kinematics' pull toward the posture it starts from (per rad^2): it picks the
#: nearest solution in the null space and keeps a step within its linearisation
IK_REGULARISER = 1e3
#: the largest change of a joint angle in one inverse-kinematics step, rad
IK_MAX_STEP_RAD = 0.3

#: (task, precision) pairs an inverse kinematics solves
Weighted = list[tuple[TaskVariable, float]]


def _ik_gauss_newton(configuration: Configuration, phase: PhaseSpace, x: np.ndarray,
                     tasks: Weighted, steps: int, anchored: bool = True) -> np.ndarray:
    """Damped Gauss-Newton inverse kinematics from x = (q, qdot) on ``tasks`` [(task, rho)]
    (the module docstring); returns (q, 0). ``anchored``: with the pull toward the start
    posture (False: :func:`_ik_levenberg_marquardt`). It stops after ``steps`` or when no
    joint moves by more than 1e-5 rad."""
    n = DOF
    q_start = np.array(x[:n], float)
    q = q_start.copy()
    mu = IK_REGULARISER
    for _ in range(steps):
        configuration.update(q)
        H = mu * np.eye(n)
        g = -mu * (q - q_start) if anchored else np.zeros(n)
        for task, rho in tasks:
            phi, J = task.compute(configuration)
            JtW = rho * J.T
            H += JtW @ J
            g += JtW @ (task.target - phi)
        dq = np.linalg.solve(H, g)
        largest = float(np.abs(dq).max())
        if largest > IK_MAX_STEP_RAD:
            dq *= IK_MAX_STEP_RAD / largest
        q += dq
        if largest < 1e-5:
            break
    return np.r_[q, np.zeros(n)]


def _ik_levenberg_marquardt(configuration: Configuration, phase: PhaseSpace, x: np.ndarray,
                            tasks: Weighted, steps: int) -> np.ndarray:
    """Levenberg-Marquardt inverse kinematics from x = (q, qdot) on ``tasks`` [(task, rho)]:
    Gauss-Newton steps damped by mu, without the pull toward the start (the module
    docstring); returns (q, 0)."""
    return _ik_gauss_newton(configuration, phase, x, tasks, steps, anchored=False)


def _ik_eq8(configuration: Configuration, phase: PhaseSpace, x: np.ndarray, tasks: Weighted,
            steps: int) -> np.ndarray:
    """Inverse kinematics as Eq. 8 iterated ``steps`` times from x = (q, qdot) on ``tasks``
    [(task, rho)], with all joint velocities damped (nu = 1e2): the controller's motion toward
    the tasks, which ends where it comes to rest."""
    active = []
    for task, rho in tasks:
        weighted = copy.copy(task)
        weighted.rho, weighted.nu = rho, 0.0
        active.append(weighted)
    active.append(JointVector(nu=1e2))
    for _ in range(steps):
        x = eq8_step(phase, active, configuration, x, linearise_at="prediction")
    return x


#: the warm start's inverse kinematics by name (``problem.info["warm_start_ik"]``) with its
#: default numbers of steps for the interior and the final waypoints
WARM_START_IK = {"eq8": (_ik_eq8, 120, 200), "gauss-newton": (_ik_gauss_newton, 20, 40),
                 "levenberg-marquardt": (_ik_levenberg_marquardt, 2, 20)}


def _final_tasks(problem: Problem) -> Weighted:
    """The tasks conditioned at T (as slice T evaluates them) with their precisions there,
    LIM weighted :data:`WARM_START_LIMIT_GAIN` times more."""
    T = problem.T
    final = []
    for st in problem.tasks:
        if st.rho[T] > 0.0:
            gain = WARM_START_LIMIT_GAIN if isinstance(st.task, JointLimitCost) else 1.0
            final.append((st.task_at(T), gain * st.rho[T]))
    return final


def _retargeted(tasks: Weighted, goal: TaskVariable, target: np.ndarray) -> Weighted:
    """``tasks`` with ``goal`` aiming at ``target`` instead."""
    moved = copy.copy(goal)
    moved.target = target
    return [(moved if task is goal else task, rho) for task, rho in tasks]


def initial_trajectory(problem: Problem, steps: int | None = None,
                       final_steps: int | None = None) -> np.ndarray:
    """A warm start (T+1, 2n) through inverse-kinematics waypoints on the tasks conditioned at
    the final slice, COL and LIM included, LIM weighted :data:`WARM_START_LIMIT_GAIN` times
    more.

    If the problem names an approach height (``info["approach_m"]``), the path first goes to
    the posture with the end-effector target raised by that height (fraction
    ``info["approach_at"]`` of the horizon), with the hand opened to ``info["preshape"]`` if
    given, then descends: a reach comes from above with an open hand. If it also names a lift
    (``info["lift_at"]``, a place), the path first lifts the goal point straight up from where
    it starts to the approach's height (the higher of start and target plus the approach
    height) at that fraction of the horizon, then carries it to above the target: a place
    lifts the object off its support before moving it. The waypoints are joined
    by a C1 cubic path that passes the interior ones without stopping (:func:`_through`).
    Each waypoint's inverse kinematics starts where the previous one ended and runs ``steps``
    steps, the final one ``final_steps`` (defaults: :data:`WARM_START_IK`), by the method
    ``info["warm_start_ik"]`` names: Eq. 8 iterated (:func:`_ik_eq8`, the default: the posture
    move's, and the one-shot reach's second start), "gauss-newton" (:func:`_ik_gauss_newton`,
    the place's, and every anytime plan's: far cheaper, for the same number of sweeps) or
    "levenberg-marquardt" (:func:`_ik_levenberg_marquardt`, the one-shot reach's first start,
    with 2 steps toward the approach posture: an interior waypoint is passed, not reached). On
    the paper scene's reaches at T = 400 Levenberg-Marquardt takes a fifth of Eq. 8's time and
    AICO's plans from it cost less (506 and 513 against 512 and 531), but not every reach
    converges from it (:data:`pbi.motion.planner.FIRST_START_SWEEPS`), and as the anytime
    reach's warm start, the five scenes a 50-scene campaign failed with it were all cleared
    with Gauss-Newton's (objects pushed or toppled at the grasp).
    """
    T = problem.T
    configuration = Configuration(problem.model, problem.belief)
    phase = problem.phase
    final = _final_tasks(problem)
    ik, default_steps, default_final = WARM_START_IK[problem.info.get("warm_start_ik", "eq8")]
    steps = default_steps if steps is None else steps
    final_steps = default_final if final_steps is None else final_steps
    x = problem.x0.copy()
    waypoints = [(0, x[:DOF].copy())]
    rise = problem.info.get("approach_m", 0.0)
    goal_task = problem.info.get("goal_task")

    if rise > 0 and goal_task is not None:
        target = goal_task.target.copy()
        lift_at = problem.info.get("lift_at")
        if lift_at is not None:
            configuration.update(x[:DOF])
            start = goal_task.compute(configuration)[0].copy()
            top = max(start[2], target[2]) + rise
            lift = _retargeted(final, goal_task, np.array([start[0], start[1], top]))
            x = ik(configuration, phase, x, lift, steps)
            waypoints.append((int(lift_at * T), x[:DOF].copy()))
        stage = _retargeted(final, goal_task, target + np.array([0.0, 0.0, rise]))
        preshape = problem.info.get("preshape")
        if preshape is not None:  # open the hand on the way, so that it descends open
            opened = JointVector(HAND_JOINT_INDICES, target=preshape, name="preshape")
            stage.append((opened, 1e4))
        x = ik(configuration, phase, x, stage, steps)
        waypoints.append((int(problem.info.get("approach_at", 0.6) * T), x[:DOF].copy()))
    x = ik(configuration, phase, x, final, final_steps)
    waypoints.append((T, x[:DOF].copy()))
    return _through(waypoints, T, problem.phase.params.tau_s)


def _through(waypoints: Sequence[tuple[int, np.ndarray]], T: int, tau: float) -> np.ndarray:
    """(T+1, 2n): a C1 joint path through ``waypoints`` [(slice, q)], at rest at both ends.

    Cubic Hermite segments; an interior waypoint's velocity is the slope between its two
    neighbours, so the path does not stop there (a stop is a kink AICO is slow to smooth). The
    path arrives at the last waypoint at T - 1 and stays there. The velocities are the joint
    angles' backward differences, qdot_t = (q_t - q_{t-1}) / tau, as in the model's dynamics
    (x_t = A x_{t-1} + B u gives q_t = q_{t-1} + tau qdot_t): the path's own derivative differs
    from them by O(tau^2 qddot) in q_t - A x_{t-1}, which W^-1 (position variance ~1e-7)
    prices at thousands (the paper-scene reach's warm start: control cost 362 against 14).
    """
    ts = [t for t, _ in waypoints]
    ts[-1] = T - 1
    qs = [np.asarray(q, float) for _, q in waypoints]
    vs = [np.zeros(DOF)]
    for i in range(1, len(qs) - 1):
        vs.append((qs[i + 1] - qs[i - 1]) / ((ts[i + 1] - ts[i - 1]) * tau))
    vs.append(np.zeros(DOF))
    out = np.zeros((T + 1, 2 * DOF))
    for i in range(len(qs) - 1):
        t0, t1 = ts[i], ts[i + 1]
        dt = (t1 - t0) * tau
        s = np.linspace(0.0, 1.0, t1 - t0 + 1)[:, None]
        h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
        h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
        out[t0:t1 + 1, :DOF] = h00 * qs[i] + h10 * dt * vs[i] + h01 * qs[i + 1] \
            + h11 * dt * vs[i + 1]
    out[T, :DOF] = qs[-1]
    out[1:, DOF:] = (out[1:, :DOF] - out[:-1, :DOF]) / tau
    return out
