"""Anytime motion: execute the first part of an AICO plan while the rest is refined.

A receding horizon with one switch, on top of the solver's public API (:class:`~pbi.motion.
trajectory_problem.Problem`, :func:`~pbi.motion.aico.solve`, :class:`~pbi.motion.aico.
AicoResult`). For a problem P over the slices t = 0..T with the warm start x^ws (T+1, 2n)
(:func:`~pbi.motion.warm_start.initial_trajectory`):

1. **Window.** The sub-problem P[0:W] (W = ``window`` slices): P's tasks with their
   precisions of slices 0..W, and at slice W a soft terminal cost towards the warm start's
   later part,

       rho_end |q^ws_W - q_W|^2 + nu_end |qdot^ws_W - qdot_W|^2,

   a joint-vector task that stands in for what the slices after W want. AICO from
   x^ws_{0:W}, at most ``window_sweeps`` sweeps (default 50, as many as a one-shot plan may
   take: the window's convergence is the criterion, not a count of sweeps; the paper-scene
   reach's and place's windows take 1 and 2), to its own convergence (a sweep's change of
   every joint angle below tolerance and its cost's relative change below ``cost_tolerance``:
   the window's task costs have converged). The window is good enough to start when it
   converged and keeps the collision margin (less the assessment's slack) on the slices
   0..t_s it will execute (:func:`window_clearance`); otherwise the one-shot plan is solved
   (from the same warm start) and executed instead. The warm start's inverse kinematics is
   Gauss-Newton by default (``warm_start_ik``), the cheaper of the two.
2. **Execution starts** with the window's slices; the feedback controller (Eq. 8 with the
   plan's backward messages, :mod:`pbi.motion.execution`) follows them.
3. **Refinement.** While slices 1..t_s are executed (t_s = ``switch``), the sub-problem
   P[t_s:T] is solved from the window's predicted state at t_s, x0' = x^w_{t_s} (its start
   state, held exactly, as AICO holds any start), initialised with x^w_{t_s..W} followed by
   x^ws_{W+1..T}, to convergence.
4. **Switch.** The executed plan is the window's slices 0..t_s followed by the refinement's
   slices 1..T-t_s (global t_s+1..T): beliefs, backward messages and planned task messages
   stitched at t_s (:func:`stitch`). The refinement starts from x^w_{t_s} exactly, so the
   planned q and qdot are continuous at the switch; the feedback law changes its message
   between step t_s and step t_s+1, from the window's message of slice t_s+1 to the
   refinement's of its slice 1. Both summarise a plan through the same state at t_s, so the
   commands they give from the same controller state differ by about tau^2 times the
   difference of the two plans' accelerations there (see ``tests/test_motion_anytime.py``).

Everything is decided by slice counts, never by measured times: the same inputs give the same
plans. The plans are computed one after the other; the wall times are accounted for as a
robot that runs the refinement in parallel with its motion would see them
(:class:`AnytimeTiming`): the motion starts at ``first_motion_s`` (warm start, window solve
and its clearance check), the refinement's compute time ``refine_s`` runs in parallel with
the execution of slices 1..t_s (t_s tau seconds), and the robot waits at the switch only for
``max(0, refine_s - t_s tau)``:

    routine_s = first_motion_s + T tau + wait_s,    one_shot_routine_s = one_shot_s + T tau

(the one-shot plan's time: warm start and AICO on P, :func:`pbi.motion.planner.plan_reach`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from pbi.belief.configuration import Configuration
from pbi.control.tasks import COLLISION_MARGIN_M, CollisionCost, JointVector
from pbi.errors import SettingError
from pbi.motion.aico import AicoParameters, AicoResult, solve
from pbi.motion.assessment import MARGIN_SLACK_M, PlanReport, assess
from pbi.motion.trajectory_problem import Problem, final_only
from pbi.motion.warm_start import WARM_START_IK, initial_trajectory


@dataclass(frozen=True)
class AnytimeSettings:
    """``window``: the first window's slices W; ``switch``: the slice t_s at which the
    controller switches to the refined plan (0 < t_s < W < T); ``window_sweeps``: the window's
    largest number of AICO sweeps; ``end_rho``, ``end_nu``: the precisions of the window's
    terminal cost towards the warm start (joint angles, joint velocities)."""

    window: int = 100
    switch: int = 50
    window_sweeps: int = 50
    end_rho: float = 1e5
    end_nu: float = 1e3
    #: the warm start's inverse kinematics (``pbi.motion.warm_start.WARM_START_IK``), or None
    #: for the problem's own choice
    warm_start_ik: str | None = "gauss-newton"

    def __post_init__(self) -> None:
        if not 0 < self.switch < self.window:
            raise SettingError("switch", f"expected 0 < switch < window ({self.window}), got "
                                         f"{self.switch}")
        if self.window_sweeps < 1:
            raise SettingError("window_sweeps", f"expected at least 1, got {self.window_sweeps}")
        if self.warm_start_ik is not None and self.warm_start_ik not in WARM_START_IK:
            raise SettingError("warm_start_ik", f"expected one of {sorted(WARM_START_IK)} or "
                                                f"None, got {self.warm_start_ik!r}")
        if self.end_rho < 0 or self.end_nu < 0:
            raise SettingError("end_rho", "the terminal precisions must not be negative")


@dataclass(frozen=True)
class AnytimeTiming:
    """Wall times (s) of an anytime plan (the module docstring): ``first_motion_s`` from the
    request to the first command; ``refine_s`` the refinement's compute time; ``wait_s`` how
    long the robot waits at the switch; ``routine_s`` until the T slices are executed;
    ``execution_s`` = T tau; ``parts_s``: where ``first_motion_s`` went (``warm_start``,
    ``window``: its sweeps, ``check``: its clearance)."""

    first_motion_s: float
    refine_s: float
    wait_s: float
    execution_s: float
    parts_s: tuple[tuple[str, float], ...] = ()

    @property
    def routine_s(self) -> float:
        return self.first_motion_s + self.execution_s + self.wait_s


@dataclass(frozen=True)
class AnytimePlan:
    """An anytime plan of ``problem``: the ``window`` (its problem and result), the
    ``refined`` remainder (None when the window was not good enough and ``result`` is the
    one-shot plan), the switch slice, the stitched ``result`` the controller follows over the
    whole horizon, its ``report`` (:func:`pbi.motion.assessment.assess` on ``problem``), the
    window's clearance over the slices it executes, and the timing."""

    problem: Problem
    window_problem: Problem
    window: AicoResult
    refined: AicoResult | None
    switch: int
    result: AicoResult
    report: PlanReport
    window_clearance_m: float
    timing: AnytimeTiming
    #: why the one-shot plan was executed instead (None when the anytime plan was)
    fallback: str | None = None

    @property
    def time_s(self) -> float:
        """The planning time before the first command (as :attr:`pbi.motion.planner.Plan.
        time_s` is for a one-shot plan)."""
        return self.timing.first_motion_s


def sub_problem(problem: Problem, first: int, last: int, x0: np.ndarray) -> Problem:
    """P[first:last]: the slices first..last of ``problem`` as a problem of its own from the
    start state ``x0``, its tasks with their precisions (and collision pair masks) of those
    slices; its slice t is the problem's slice first + t."""
    if not 0 <= first < last <= problem.T:
        raise ValueError(f"sub_problem: expected 0 <= first < last <= {problem.T}, got "
                         f"{first}, {last}")
    part = Problem(problem.model, problem.belief, np.array(x0, float), last - first, [],
                   problem.phase, name=f"{problem.name} [{first}:{last}]",
                   info={**problem.info, "slices": (first, last)})
    for st in problem.tasks:
        masks = None if st.pair_masks is None else st.pair_masks[first:last + 1]
        part.schedule(st.task, st.rho[first:last + 1], st.nu[first:last + 1], st.live, masks)
    return part


def stitch(head: AicoResult, tail: AicoResult, switch: int) -> AicoResult:
    """The plan that follows ``head`` over slices 0..switch and ``tail`` (solved from head's
    state at ``switch``) after it: beliefs, estimates, backward and planned task messages of
    head's slices 0..switch and tail's 1.., tail's sweeps and convergence."""
    if not np.array_equal(tail.b[0], head.b[switch]):
        raise ValueError("stitch: the tail plan must start from the head's state at the switch")

    def join(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.concatenate([a[:switch + 1], b[1:]])

    return AicoResult(join(head.b, tail.b), join(head.xhat, tail.xhat),
                      join(head.V_inv, tail.V_inv), join(head.V_inv_v, tail.V_inv_v),
                      join(head.R_plan, tail.R_plan), join(head.r_plan, tail.r_plan),
                      tail.sweeps, tail.stop_reason, tail.converged, head.wall_s + tail.wall_s,
                      tail.start_cost, tail.start_wall_s)


def window_clearance(problem: Problem, b: np.ndarray, last: int) -> float:
    """The smallest distance, over slices 0..``last`` of the beliefs b, among the pairs each
    collision task of ``problem`` counts at that slice and finds inside its margin (its margin
    when none is; the fingers' pairs with the fixed geometry with their allowance, as a plan's
    check counts them): whether the executed part of a window keeps the margin. The pairs' distance
    bounds are screened over all the slices at once; exact distances only where a counted
    pair's bound is inside the margin."""
    configuration = Configuration(problem.model, problem.belief)
    n = problem.phase.n
    poses = []
    for t in range(last + 1):
        configuration.update(b[t, :n])
        poses.append(configuration.geom_poses())
    xpos, xmat = np.array([p[0] for p in poses]), np.array([p[1] for p in poses])
    best = np.inf
    for st in problem.tasks:
        if not isinstance(st.task, CollisionCost):
            continue
        margin = st.task.margin_m
        best = min(best, margin)
        near = st.task.pairs.lower_bounds_many(xpos, xmat, margin) < margin
        if st.pair_masks is not None:
            near &= st.pair_masks[:last + 1]
        allowed = problem.model.with_allowance(st.task.pairs)  # as a plan's check counts
        for k in np.flatnonzero(near.any(axis=1) & (st.rho[:last + 1] > 0)):
            configuration.update(b[k, :n])
            task = st.task_at(int(k))
            assert isinstance(task, CollisionCost)  # a collision task's variant per slice
            best = min(best, task.clearance(configuration, allowed))
    return float(best)


def plan_anytime(problem: Problem, params: AicoParameters,
                 settings: AnytimeSettings | None = None) -> AnytimePlan:
    """Solve ``problem`` as an anytime plan (the module docstring) with AICO's ``params`` (the
    window's sweeps capped at ``settings.window_sweeps``)."""
    s = settings or AnytimeSettings()
    T = problem.T
    if s.window >= T:
        raise SettingError("window", f"expected fewer slices than the horizon ({T}), got "
                                     f"{s.window}")
    W, ts = s.window, s.switch
    tau = problem.phase.params.tau_s
    t0 = time.perf_counter()
    start = problem if s.warm_start_ik is None else replace(
        problem, info={**problem.info, "warm_start_ik": s.warm_start_ik})
    init = initial_trajectory(start)
    t1 = time.perf_counter()
    head = sub_problem(problem, 0, W, problem.x0)
    n = problem.phase.n
    end = JointVector(target=init[W, :n], velocity_target=init[W, n:], name="window end")
    head.schedule(end, rho=final_only(s.end_rho, W), nu=final_only(s.end_nu, W))
    window = solve(head, replace(params, max_sweeps=min(params.max_sweeps, s.window_sweeps)),
                   init=init[:W + 1])
    t2 = time.perf_counter()
    clearance = window_clearance(head, window.b, ts)
    first_motion = time.perf_counter() - t0
    parts = (("warm_start", t1 - t0), ("window", t2 - t1), ("check", t0 + first_motion - t2))
    margin = min((st.task.margin_m for st in problem.tasks if isinstance(st.task, CollisionCost)),
                 default=COLLISION_MARGIN_M)
    ready = window.converged and clearance >= margin - MARGIN_SLACK_M
    if not ready:
        why = (f"window not converged ({window.stop_reason})" if not window.converged
               else f"window clearance {clearance:.3f} m")
        full = solve(problem, params, init=init)
        first_motion = time.perf_counter() - t0
        timing = AnytimeTiming(first_motion, 0.0, 0.0, T * tau, parts)
        return AnytimePlan(problem, head, window, None, ts, full, assess(problem, full),
                           clearance, timing, why)
    r0 = time.perf_counter()
    tail_problem = sub_problem(problem, ts, T, window.b[ts])
    tail_init = np.concatenate([window.b[ts:], init[W + 1:]])
    refined = solve(tail_problem, params, init=tail_init)
    result = stitch(window, refined, ts)
    refine = time.perf_counter() - r0
    timing = AnytimeTiming(first_motion, refine, max(0.0, refine - ts * tau), T * tau, parts)
    return AnytimePlan(problem, head, window, refined, ts, result, assess(problem, result),
                       clearance, timing)
