"""AICO: approximate inference control (Toussaint, ICML 2009) over t = 0..T.

The same model as Eq. 8 (:mod:`pbi.control.eq8`): x_t = A x_{t-1} + noise of covariance
W = Q + B H^-1 B^T, and at every slice t a task message (r_t, R_t) from linearising the
conditioned task variables at the current estimate xhat_t. With
Shat = (S_{t-1}^-1 + R_{t-1})^-1 and Vhat = (V_{t+1}^-1 + R_{t+1})^-1 the messages are

    forward   s_t = A Shat (S_{t-1}^-1 s_{t-1} + r_{t-1}),      S_t = W + A Shat A^T
    backward  v_t = A^-1 Vhat (V_{t+1}^-1 v_{t+1} + r_{t+1}),   V_t = A^-1 (W + Vhat) A^-T
    belief    b_t = (S_t^-1 + V_t^-1 + R_t)^-1 (S_t^-1 s_t + V_t^-1 v_t + r_t)

Both messages are kept in information form (precision P and P times the mean), because
V_T^-1 = 0 and R_t is usually singular. With P = S_{t-1}^-1 + R_{t-1}, p = S_{t-1}^-1 s_{t-1}
+ r_{t-1} and P' = A^-T P A^-1, p' = A^-T p, the forward update is, by the Woodbury identity
(valid for singular P'), with K = W^-1 + P':

    S_t^-1 = P' - P' K^-1 P',      S_t^-1 s_t = p' - P' K^-1 p',

and the backward update, with P = V_{t+1}^-1 + R_{t+1}, p = V_{t+1}^-1 v_{t+1} + r_{t+1} and
K = W^-1 + P (W acts in the space of x_{t+1}, where P lives):

    V_t^-1 = A^T (P - P K^-1 P) A,      V_t^-1 v_t = A^T (p - P K^-1 p).

Precision and precision-times-mean are stored side by side as one (2n, 2n+1) array [P p], so
that each update adds and transforms both with one operation. The backward update and the
parallel schedule's unroll below run compiled (:mod:`pbi.motion.messages`), for the A of the
pseudo-dynamics, [[I, tau I], [0, I]]. The start is
s_0 = x_0 with S_0^-1 = 1e12 I (a very precise start); slice 0 is never moved.

Sweeps, ``schedule="sequential"`` (Toussaint's sweeps with local iterations).
Forward over t = 1..T, then backward over t = T-1..1. At each slice: update its
message from the neighbour just visited, then repeat up to ``max_repeats`` times: linearise the
tasks at xhat_t, compute b_t, move xhat_t <- xhat_t + alpha (b_t - xhat_t), while
|b_t - xhat_t| exceeds ``repeat_threshold``. A slice's linearisation is reused while its joint
angles moved less than ``relinearise_rad`` since (exact for linear task maps); the cost of a
slice within that distance uses the linearisation's first-order prediction of phi
(:mod:`pbi.motion.linearisation`, which also decides what is evaluated stacked over the
slices). In the first
sweep there are no backward messages yet: with a warm start its forward pass only passes the
messages on (linearised at the warm start); without one it starts every slice at the forward
message's mean (the greedy Eq. 8 rollout).

``schedule="parallel"``: every slice's task message at xhat_t, then the backward messages over
t = T-1..0 with these task messages fixed, then the beliefs forward from b_0 = x_0,

    b_t = (W^-1 + V_t^-1 + R_t)^-1 (W^-1 A b_{t-1} + V_t^-1 v_t + r_t),

the most likely x_t given b_{t-1} and everything after t (see :meth:`Aico._unroll`; the
forward messages are not needed). With the linearisations fixed this is the exact solution of
the linearised (and damped) whole-trajectory problem, a Gauss-Newton (Levenberg-Marquardt with
the damping below) step; ``alpha`` and the repeats do not apply.
Every slice that moved is linearised once per sweep (at the beliefs, when their cost is
evaluated), where the sequential schedule linearises it up to twice per visit.

A sweep's result is its beliefs b_{0:T}; the next sweep starts with xhat = b.

Damping (Levenberg-Marquardt style). Each slice's task message carries an extra factor
N(x_t | xref_t, lambda^-1 I) toward the beliefs xref of the last accepted sweep. After a sweep
the cost

    C = sum_t sum_i [rho_i |y*_i - phi_i(q_t)|^2 + nu_i |ydot*_i - J_i qdot_t|^2]
        + sum_{t>=1} (x_t - A x_{t-1})^T W^-1 (x_t - A x_{t-1})

of the new beliefs (the objective AICO minimises; each slice's task part from its
linearisation's quadratic model, evaluated stacked over the slices) is compared with the last
accepted one (a warm start counts as accepted): if it rose, the sweep is rejected
(beliefs and messages go back) and lambda grows x10 (to at least ``min_damping``, and from 0
to 1: an undamped sweep repeated would be rejected again); otherwise it shrinks /10, not below
``min_damping`` (a start value of 0 runs undamped until the first rejection). It stops
(converged) when an accepted sweep run with lambda <= 10 min_damping changed the joint angles
by less than ``tolerance`` (max over t of |dq_t|_inf, rad) and lowered the cost by less than
the fraction ``cost_tolerance``, or a rejected one run with lambda <= min_damping did (no small
step improves it: a small change under heavy damping is not convergence); otherwise after
``max_sweeps``, or when lambda exceeds ``max_damping``.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np

from pbi.belief.belief import Belief
from pbi.belief.configuration import Configuration
from pbi.belief.kinematic_model import KinematicModel
from pbi.control.cholesky import cholesky_half_solve, cholesky_solve
from pbi.control.eq8 import BackwardMessage, PhaseSpace
from pbi.control.tasks.alignment import AxisAlignment
from pbi.control.tasks.base import JointSpaceTask, TaskVariable
from pbi.control.tasks.collision import CollisionCost
from pbi.motion import messages

log = logging.getLogger(__name__)

START_PRECISION = 1e12
SCHEDULES = ("sequential", "parallel")


@dataclass
class ScheduledTask:
    """A task variable with its precisions per time slice: ``rho`` (T+1,), ``nu`` (T+1,).

    ``live`` tasks (COL, LIM) are evaluated at the current state again when the trajectory is
    executed; the others' messages along the plan are folded into the feedback law.
    ``pair_masks`` (T+1, K) bool, for a collision task: which of its pairs count at each slice.
    """

    task: TaskVariable
    rho: np.ndarray
    nu: np.ndarray
    live: bool = False
    pair_masks: np.ndarray | None = None
    #: per slice, the task evaluated there (one task per distinct pair mask)
    _by_slice: list[TaskVariable] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.pair_masks is None:
            self._by_slice = [self.task] * len(self.rho)
            return
        if not isinstance(self.task, CollisionCost):
            raise ValueError("pair_masks: only a collision task has pairs to mask")
        masks = np.asarray(self.pair_masks, bool)
        if masks.shape != (len(self.rho), len(self.task.pairs)):
            raise ValueError(f"pair_masks: expected shape {(len(self.rho), len(self.task.pairs))}"
                             f", got {masks.shape}")
        masks.setflags(write=False)
        self.pair_masks = masks
        variants: dict[bytes, TaskVariable] = {}
        self._by_slice = []
        for row in masks:
            key = row.tobytes()
            if key not in variants:
                variants[key] = self.task.with_pair_mask(row)
            self._by_slice.append(variants[key])

    def active(self, t: int) -> bool:
        return self.rho[t] > 0.0 or self.nu[t] > 0.0

    def task_at(self, t: int) -> TaskVariable:
        """The task variable as slice t evaluates it (with that slice's pair mask)."""
        return self._by_slice[t]


@dataclass
class Problem:
    """A trajectory problem: the internal model (``model``, ``belief``), start state x0 (2n,),
    horizon T, scheduled tasks, the phase-space model."""

    model: KinematicModel
    belief: Belief
    x0: np.ndarray
    T: int
    tasks: list[ScheduledTask]
    phase: PhaseSpace
    name: str = "problem"
    #: for reports: what the problem is about (object ids, targets)
    info: dict = field(default_factory=dict)

    def schedule(self, task: TaskVariable, rho=0.0, nu=0.0, live: bool = False,
                 pair_masks: np.ndarray | None = None) -> ScheduledTask:
        """Add ``task`` with precisions per slice (scalars or arrays of T+1) and, for a
        collision task, the pairs it counts per slice (``pair_masks`` (T+1, K))."""
        st = ScheduledTask(task, _profile(rho, self.T), _profile(nu, self.T), live, pair_masks)
        self.tasks.append(st)
        return st


def _profile(value, T: int) -> np.ndarray:
    arr = np.asarray(value, float)
    if arr.ndim == 0:
        return np.full(T + 1, float(arr))
    if arr.shape != (T + 1,):
        raise ValueError(f"precision profile: expected {T + 1} values, got {arr.shape}")
    return arr.copy()


def final_only(value: float, T: int, last: int = 1) -> np.ndarray:
    """A precision profile that is ``value`` on the last ``last`` slices and 0 before."""
    p = np.zeros(T + 1)
    p[T + 1 - last:] = value
    return p


#: (task index, phi (d,), J (d, n)) of one task at one slice
Item = tuple[int, np.ndarray, np.ndarray]


class Linearisation:
    """The tasks active at a slice linearised at q0 (see the module docstring): ``q`` (n,),
    ``items`` [(k, phi, J)], the task message ``Ra`` = [R r] (2n, 2n+1) and the quadratic
    model's ``Hq``, ``gq``, ``cq``, ``Hv``, ``gv``, ``cv``."""

    __slots__ = ("q", "items", "Ra", "R", "r", "Hq", "gq", "cq", "Hv", "gv", "cv")

    @classmethod
    def at(cls, q: np.ndarray, items: list[Item], tasks: list[ScheduledTask], t: int
           ) -> Linearisation:
        """The linearisation of slice t at q (n,) from its items [(k, phi, J)]."""
        return cls.many(q[None, :], [items], tasks, [t])[0]

    @classmethod
    def many(cls, qs: np.ndarray, items: list[list[Item]], tasks: list[ScheduledTask],
             ts: list[int]) -> list[Linearisation]:
        """The linearisations of several slices ``ts`` at qs (S, n) with items [(k, phi, J)]
        each, whose tasks and precisions agree (the same k, rho and nu in the same order),
        computed stacked over the slices."""
        S, n = qs.shape
        t0 = ts[0]
        Ra = np.zeros((S, 2 * n, 2 * n + 1))
        parts = {}
        for half, weight in (("q", "rho"), ("v", "nu")):
            Js, ys, ws = [], [], []
            for j, (k, _, J0) in enumerate(items[0]):
                st = tasks[k]
                w = getattr(st, weight)[t0]
                if w <= 0.0:
                    continue
                Js.append(np.array([it[j][2] for it in items]))
                if half == "q":
                    ys.append(st.task.target - np.array([it[j][1] for it in items]))
                else:
                    ys.append(np.broadcast_to(st.task.velocity_target, (S, J0.shape[0])))
                ws.append(np.full(J0.shape[0], w))
            if not Js:
                parts[half] = (np.zeros((S, n)), np.zeros(S))
                continue
            J, y, w = np.concatenate(Js, 1), np.concatenate(ys, 1), np.concatenate(ws)
            JtW = np.swapaxes(J, 1, 2) * w
            sl = slice(0, n) if half == "q" else slice(n, 2 * n)
            Ra[:, sl, sl] = JtW @ J
            g = np.einsum("sij,sj->si", JtW, y)
            parts[half] = (g, np.einsum("j,sj,sj->s", w, y, y))
        gq, cq = parts["q"]
        gv, cv = parts["v"]
        Ra[:, :n, -1] = gq + np.einsum("sij,sj->si", Ra[:, :n, :n], qs)
        Ra[:, n:, -1] = gv
        out = []
        for i in range(S):
            lin = cls.__new__(cls)
            lin.q, lin.items, lin.Ra = qs[i].copy(), items[i], Ra[i]
            lin.R, lin.r = Ra[i, :, :-1], Ra[i, :, -1]
            lin.Hq, lin.Hv = lin.R[:n, :n], lin.R[n:, n:]
            lin.gq, lin.cq, lin.gv, lin.cv = gq[i], float(cq[i]), gv[i], float(cv[i])
            out.append(lin)
        return out

    def cost(self, x: np.ndarray) -> float:
        """The linearised task cost at x = (q, qdot) (2n,)."""
        n = self.q.shape[0]
        dq, qd = x[:n] - self.q, x[n:]
        return float(self.cq - 2.0 * self.gq @ dq + dq @ self.Hq @ dq
                     + self.cv - 2.0 * self.gv @ qd + qd @ self.Hv @ qd)


class TrajectoryLinearisation:
    """Every slice's :class:`Linearisation` of a problem's tasks (``lin``, T+1, None until
    computed), on a configuration of its own, and the arrays they stack into."""

    def __init__(self, problem: Problem, relinearise_rad: float):
        self.problem = problem
        self.relinearise_rad = relinearise_rad
        self.configuration = Configuration(problem.model, problem.belief)
        T, tasks = problem.T, problem.tasks
        self.n = problem.phase.n
        self.lin: list[Linearisation | None] = [None] * (T + 1)
        self._stack: dict | None = None
        #: per slice, the indices of the scheduled tasks active there
        self.active = [[k for k, st in enumerate(tasks) if st.active(t)] for t in range(T + 1)]
        #: per slice, its tasks with their precisions (slices that agree are linearised
        #: together by linearise_many)
        self._layout = [tuple((k, tasks[k].rho[t], tasks[k].nu[t]) for k in self.active[t])
                        for t in range(T + 1)]

    def linearise(self, xhat: np.ndarray, t: int) -> Linearisation:
        """Slice t's linearisation at xhat_t, reused while xhat_t moved less than
        ``relinearise_rad`` since."""
        q = xhat[t, :self.n]
        lin = self.lin[t]
        if lin is not None and np.abs(lin.q - q).max() <= self.relinearise_rad:
            return lin
        c, tasks = self.configuration, self.problem.tasks
        c.update(q)
        items = [(k, *tasks[k].task_at(t).compute(c)) for k in self.active[t]]
        lin = self.lin[t] = Linearisation.at(q, items, tasks, t)
        return lin

    def linearise_many(self, xhat: np.ndarray, ts: list[int]) -> None:
        """Linearise the slices ``ts`` at xhat, as :meth:`linearise` does one by one, the
        tasks' values computed stacked where they can be (see the module docstring)."""
        if not ts:
            return
        values = self._values(xhat, ts)
        tasks = self.problem.tasks
        groups: dict[tuple, list[int]] = {}
        for t in ts:
            groups.setdefault(self._layout[t], []).append(t)
        for group in groups.values():
            items = [[(k, *values[t, k]) for k in self.active[t]] for t in group]
            for t, lin in zip(group, Linearisation.many(xhat[group, :self.n], items, tasks,
                                                        group), strict=True):
                self.lin[t] = lin

    def _values(self, xhat: np.ndarray, ts: list[int]) -> dict[tuple[int, int], tuple]:
        """(phi, J) of every active task k at every slice t in ``ts``, keyed (t, k)."""
        c, tasks, n = self.configuration, self.problem.tasks, self.n
        values: dict[tuple[int, int], tuple] = {}
        joint: dict[int, list[int]] = {}
        axes: dict[int, list[tuple]] = {}
        screened: dict[int, list[tuple]] = {}
        for t in ts:
            c.update(xhat[t, :n])
            for k in self.active[t]:
                task = tasks[k].task_at(t)
                if isinstance(task, JointSpaceTask):
                    joint.setdefault(k, []).append(t)
                elif isinstance(task, AxisAlignment):
                    axes.setdefault(k, []).append(
                        (t, task.axis_of(c), c.frame_rotation_jacobian(task.frame)))
                elif isinstance(task, CollisionCost):
                    screened.setdefault(k, []).append((t, *c.geom_poses(), task.pair_mask))
                else:
                    values[t, k] = task.compute(c)
        for k, slices in joint.items():
            phi, J = tasks[k].task.compute_many(xhat[slices, :n])
            for i, t in enumerate(slices):
                values[t, k] = (phi[i], J[i])
        for k, entries in axes.items():
            phi, J = tasks[k].task.compute_many(np.array([e[1] for e in entries]),
                                                np.array([e[2] for e in entries]))
            for i, (t, _, _) in enumerate(entries):
                values[t, k] = (phi[i], J[i])
        for k, entries in screened.items():
            values.update(self._screened(xhat, tasks[k], k, entries))
        return values

    def _screened(self, xhat: np.ndarray, st: ScheduledTask, k: int, entries: list[tuple]
                  ) -> dict[tuple[int, int], tuple]:
        """A collision task at many slices [(t, geom_xpos, geom_xmat, pair mask)]: the
        slices with a counted pair bounded inside the margin computed exactly, phi = 0 and
        J = 0 (what the task gives) at the others."""
        task = st.task
        bounds = task.pairs.lower_bounds_many(np.array([e[1] for e in entries]),
                                              np.array([e[2] for e in entries]))
        near = bounds < task.margin_m
        masks = [e[3] for e in entries]
        if all(m is not None for m in masks):
            near &= np.array(masks)
        elif any(m is not None for m in masks):
            near &= np.array([np.ones(len(task.pairs), bool) if m is None else m for m in masks])
        far = (np.zeros(1), np.zeros((1, self.n)))  # shared, read-only
        c = self.configuration
        out = {}
        for (t, *_), any_near in zip(entries, near.any(axis=1), strict=True):
            if any_near:
                c.update(xhat[t, :self.n])
                out[t, k] = st.task_at(t).compute(c)
            else:
                out[t, k] = far
        return out

    def stacked(self, xhat: np.ndarray) -> dict:
        """The linearisations of slices 1..T stacked (q, Hq, Hv, gq, gv, c = c_q + c_v, the
        task message [R r]), every slice that moved more than ``relinearise_rad`` since its
        linearisation (or has none) linearised again at xhat first."""
        T, n = self.problem.T, self.n
        st = self._stacked()
        far = np.abs(st["q"][1:] - xhat[1:, :n]).max(axis=1) > self.relinearise_rad
        moved = [t for t in range(1, T + 1) if self.lin[t] is None or far[t - 1]]
        if moved:
            self.linearise_many(xhat, moved)
            st = self._stacked(moved)
        return st

    def _stacked(self, rows: list[int] | None = None) -> dict:
        """The stacked arrays; a row is refreshed when its slice's linearisation is another
        object than the one it holds (checked for ``rows`` only, if given)."""
        T, n = self.problem.T, self.n
        st = self._stack
        if st is None:
            st = self._stack = {"lin": [None] * (T + 1), "q": np.full((T + 1, n), np.inf),
                                "Hq": np.zeros((T + 1, n, n)), "Hv": np.zeros((T + 1, n, n)),
                                "gq": np.zeros((T + 1, n)), "gv": np.zeros((T + 1, n)),
                                "c": np.zeros(T + 1),
                                "Ra": np.zeros((T + 1, 2 * n, 2 * n + 1))}
        held = st["lin"]
        for t in range(1, T + 1) if rows is None else rows:
            lin = self.lin[t]
            if lin is not held[t] and lin is not None:
                held[t] = lin
                st["q"][t], st["Hq"][t], st["Hv"][t] = lin.q, lin.Hq, lin.Hv
                st["gq"][t], st["gv"][t], st["c"][t] = lin.gq, lin.gv, lin.cq + lin.cv
                st["Ra"][t] = lin.Ra
        return st

    def task_cost(self, xhat: np.ndarray) -> float:
        """sum over slices 1..T of sum_i rho_i |y*_i - phi_i|^2 + nu_i |ydot*_i - J_i qdot|^2
        at xhat (T+1, 2n), from the linearisations' quadratic models, evaluated stacked."""
        n = self.n
        st = self.stacked(xhat)
        dq = xhat[1:, :n] - st["q"][1:]
        qd = xhat[1:, n:]
        return float(st["c"][1:].sum()
                     - 2.0 * (np.einsum("ti,ti->", st["gq"][1:], dq)
                              + np.einsum("ti,ti->", st["gv"][1:], qd))
                     + np.einsum("ti,tij,tj->", dq, st["Hq"][1:], dq)
                     + np.einsum("ti,tij,tj->", qd, st["Hv"][1:], qd))

    def task_message(self, xhat: np.ndarray, t: int, which: str = "all"
                     ) -> tuple[np.ndarray, np.ndarray, float]:
        """(R_t, r_t, task cost at xhat_t) from slice t's linearisation. ``which``: "all"
        tasks, or "plan" (the non-live tasks only, for execution)."""
        lin = self.linearise(xhat, t)
        if which == "all":
            return lin.R.copy(), lin.r.copy(), lin.cost(xhat[t])
        tasks = self.problem.tasks
        planned = [(k, phi, J) for k, phi, J in lin.items if not tasks[k].live]
        if len(planned) == len(lin.items):
            return lin.R.copy(), lin.r.copy(), lin.cost(xhat[t])
        plan = Linearisation.at(lin.q, planned, tasks, t)
        return plan.R.copy(), plan.r.copy(), plan.cost(xhat[t])

    def planned_messages(self, xhat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(R, r) (T+1, 2n, 2n), (T+1, 2n) of the non-live tasks at every slice, linearised at
        xhat: :meth:`task_message` (t, "plan") for all slices, the slices with the same tasks
        and precisions stacked."""
        T, n, tasks = self.problem.T, self.n, self.problem.tasks
        Ra = np.zeros((T + 1, 2 * n, 2 * n + 1))
        self.linearise_many(xhat, [t for t in range(T + 1) if self.lin[t] is None
                                   or np.abs(self.lin[t].q - xhat[t, :n]).max()
                                   > self.relinearise_rad])
        groups: dict[tuple, list[int]] = {}
        planned: dict[int, list] = {}
        for t in range(T + 1):
            planned[t] = [it for it in self.lin[t].items if not tasks[it[0]].live]
            if planned[t]:
                key = tuple((k, tasks[k].rho[t], tasks[k].nu[t]) for k, _, _ in planned[t])
                groups.setdefault(key, []).append(t)
        for group in groups.values():
            qs = np.array([self.lin[t].q for t in group])
            lins = Linearisation.many(qs, [planned[t] for t in group], tasks, group)
            Ra[group] = [lin.Ra for lin in lins]
        return Ra[:, :, :-1].copy(), Ra[:, :, -1].copy()


@dataclass(frozen=True)
class AicoParameters:
    """The solver's settings (see the module docstring); ``schedule``: "sequential" or
    "parallel"; ``alpha``, ``repeat_threshold`` and ``max_repeats`` apply to the sequential
    schedule only."""

    schedule: str = "sequential"
    alpha: float = 0.7
    repeat_threshold: float = 0.05
    max_repeats: int = 2
    relinearise_rad: float = 1e-3
    tolerance: float = 1e-3
    cost_tolerance: float = 1e-2
    max_sweeps: int = 50
    damping: float = 1e4
    min_damping: float = 1e3
    max_damping: float = 1e13


@dataclass(frozen=True)
class Sweep:
    """One sweep: the cost of its trajectory (task and control parts), wall time since the
    solve started, whether it was accepted, the damping it ran with, and the largest change of
    a joint angle it made (rad)."""

    index: int
    cost: float
    task_cost: float
    control_cost: float
    wall_s: float
    accepted: bool
    damping: float
    change: float


@dataclass(frozen=True)
class AicoResult:
    """Beliefs ``b`` (T+1, 2n); the estimate ``xhat`` (T+1, 2n) they converged to; backward
    messages in information form ``V_inv`` (T+1, 2n, 2n), ``V_inv_v`` (T+1, 2n); the planned
    task messages of the non-live tasks ``R_plan`` (T+1, 2n, 2n), ``r_plan`` (T+1, 2n); sweeps;
    why it stopped; and the cost of the warm start, if there was one."""

    b: np.ndarray
    xhat: np.ndarray
    V_inv: np.ndarray
    V_inv_v: np.ndarray
    R_plan: np.ndarray
    r_plan: np.ndarray
    sweeps: tuple[Sweep, ...]
    stop_reason: str
    converged: bool
    wall_s: float
    #: the warm start's cost and the wall time at which it was known (None without one)
    start_cost: float | None = None
    start_wall_s: float | None = None

    @property
    def cost(self) -> float:
        accepted = [s for s in self.sweeps if s.accepted]
        return accepted[-1].cost if accepted else float("nan")

    def v(self, t: int) -> np.ndarray:
        """The backward message's mean at t (undefined at T, where V_T^-1 = 0)."""
        return np.linalg.solve(self.V_inv[t], self.V_inv_v[t])

    def feedback(self, t: int) -> BackwardMessage:
        """The message Eq. 8 uses at step t of execution: the backward message combined with
        the planned task message of slice t (its non-live tasks)."""
        return BackwardMessage(self.V_inv[t] + self.R_plan[t], self.V_inv_v[t] + self.r_plan[t])


def _not_positive_definite(t: int):
    raise np.linalg.LinAlgError(f"backward message at slice {t}: W^-1 + V^-1 + R is not "
                                "positive definite")


def _symmetric_into(out: np.ndarray, M: np.ndarray) -> None:
    """out = [(P + P^T)/2  p] for M = [P p] (2n, 2n+1): rounding leaves P slightly asymmetric."""
    P = M[:, :-1]
    np.add(P, P.T, out=out[:, :-1])
    out[:, :-1] *= 0.5
    out[:, -1] = M[:, -1]


class AicoSolver:
    """AICO on one problem: the messages, beliefs and damping of its sweeps (the module
    docstring); :meth:`run` sweeps to convergence, :func:`solve` is both in one call."""

    def __init__(self, problem: Problem, params: AicoParameters | None = None,
                 init: np.ndarray | None = None):
        self.p = params or AicoParameters()
        if self.p.schedule not in SCHEDULES:
            raise ValueError(f"schedule: expected 'sequential' or 'parallel', got "
                             f"{self.p.schedule!r}")
        self.prob = problem
        ph = problem.phase
        self.n2 = 2 * ph.n
        self.n = ph.n
        T = problem.T
        self.A, self.A_inv = ph.A, ph.A_inv
        self.W_inv = np.ascontiguousarray(ph.S_inv)
        self.A_inv_T = np.ascontiguousarray(self.A_inv.T)
        #: right-hand sides of the message updates, [P p] (2n, 2n+1)
        self._rhs = np.zeros((self.n2, self.n2 + 1))
        self._sq = np.zeros((self.n2, self.n2))
        self._W_inv_A = self.W_inv @ self.A
        tau = float(self.A[0, self.n])
        if not np.array_equal(self.A, np.block([[np.eye(self.n), tau * np.eye(self.n)],
                                                [np.zeros((self.n, self.n)), np.eye(self.n)]])):
            raise ValueError("phase: AICO's messages expect A = [[I, tau I], [0, I]]")
        #: the step of A (the compiled messages use its structure, see pbi.motion.messages)
        self._tau = tau
        # the backward step's scratch
        self._bw = np.zeros((self.n2, self.n2 + 1)), np.zeros((self.n2, self.n2 + 1))
        #: per slice t, the Cholesky factor L (lower triangle) of K_t = W^-1 + V_t^-1 + R_t,
        #: which the backward step from t computes and :meth:`_unroll` uses
        self._L = np.zeros((T + 1, self.n2, self.n2))
        self._eye = np.eye(self.n2)
        self._lam_eye = (0.0, 0.0 * self._eye)
        # messages and task messages in information form, each stored as one augmented array
        # [P p] (T+1, 2n, 2n+1) so that an update adds and multiplies precision and
        # precision-times-mean together; Sinv, Sinv_s, ... are views of them
        aug = (T + 1, self.n2, self.n2 + 1)
        self.Sa, self.Va, self.Ra = np.zeros(aug), np.zeros(aug), np.zeros(aug)
        self.Sinv, self.Sinv_s = self.Sa[:, :, :-1], self.Sa[:, :, -1]
        self.Vinv, self.Vinv_v = self.Va[:, :, :-1], self.Va[:, :, -1]
        self.R, self.r = self.Ra[:, :, :-1], self.Ra[:, :, -1]
        if init is None:
            self.b = np.repeat(problem.x0[None, :], T + 1, axis=0)
        else:
            self.b = np.array(init, float)
            if self.b.shape != (T + 1, self.n2):
                raise ValueError(f"init: expected shape {(T + 1, self.n2)}, got {self.b.shape}")
            self.b[0] = problem.x0
        self.warm = init is not None
        self._first_done = False
        self.xhat = self.b.copy()
        self.xref = self.xhat.copy()
        #: the tasks' linearisations at xhat, slice by slice
        self.linearisation = TrajectoryLinearisation(problem, self.p.relinearise_rad)
        self.damping = self.p.damping
        self.Sinv[0] = START_PRECISION * np.eye(self.n2)
        self.Sinv_s[0] = START_PRECISION * problem.x0

    # ---------------------------------------------------------------- messages
    def _set_message(self, t: int) -> None:
        """Slice t's task message at xhat_t with the damping factor toward xref_t."""
        lin = self.linearisation.linearise(self.xhat, t)
        lam = self.damping
        if lam > 0.0:
            if self._lam_eye[0] != lam:
                lam_aug = np.zeros((self.n2, self.n2 + 1))
                lam_aug[:, :-1] = lam * self._eye
                self._lam_eye = (lam, lam_aug)
            Ra = self.Ra[t]
            np.add(lin.Ra, self._lam_eye[1], out=Ra)
            Ra[:, -1] += lam * self.xref[t]
        else:
            self.Ra[t] = lin.Ra

    def _forward(self, t: int) -> None:
        P = self.Sa[t - 1] + self.Ra[t - 1]  # [P p]
        Pp = self.A_inv_T @ P  # [A^-T P  p'], then P' = A^-T P A^-1
        rhs = self._rhs
        np.matmul(Pp[:, :-1], self.A_inv, out=self._sq)
        rhs[:, :-1] = self._sq
        rhs[:, -1] = Pp[:, -1]
        # P' K^-1 [P' p'] = Y^T [Y y] with [Y y] = L^-1 [P' p'], K = L L^T
        Y = cholesky_half_solve(self.W_inv + self._sq, rhs)
        _symmetric_into(self.Sa[t], rhs - Y[:, :-1].T @ Y)

    def _backward(self, t: int) -> None:
        """V_t^-1, V_t^-1 v_t from slice t+1 (:func:`pbi.motion.messages.backward_step`),
        keeping the factor of slice t+1's K for :meth:`_unroll`.

        Not symmetrised here: the asymmetry rounding leaves stays below 1e-13 relative over
        400 slices (paper-scene reach and place), and the Cholesky factorisations read one
        triangle; :meth:`run` symmetrises what it returns."""
        if not messages.backward_step(self.Va, self.Ra, self.W_inv, self._tau, self._L, t,
                                      *self._bw):
            _not_positive_definite(t + 1)

    def _backward_pass(self) -> None:
        """The backward messages t = T-1..0 (slice 0's only completes what _unroll needs)."""
        bad = messages.backward_pass(self.Va, self.Ra, self.W_inv, self._tau, self._L)
        if bad >= 0:
            _not_positive_definite(bad)

    def _belief(self, t: int) -> np.ndarray:
        M = self.Sa[t] + self.Va[t]
        M += self.Ra[t]
        return cholesky_solve(M[:, :-1], M[:, -1])

    def _unroll(self) -> None:
        """b_t = (W^-1 + V_t^-1 + R_t)^-1 (W^-1 A b_{t-1} + V_t^-1 v_t + r_t), t = 1..T, from
        b_0 = x_0: the most likely x_t given b_{t-1}, the backward and the task messages.

        For fixed task messages the posterior over x_{0:T} is Gaussian, its mode is the vector
        of its marginal means, and given the mode's x_{t-1} the mode's x_t maximises the
        factors that involve x_t and later slices: the transition from x_{t-1}, the task
        message and the backward message (everything after t). So these b_t equal the beliefs
        of the forward and backward messages, (S_t^-1 + V_t^-1 + R_t)^-1 (...), without the
        forward messages.
        """
        self.b[0] = self.prob.x0
        messages.unroll(self._L, self.Vinv_v + self.r, self._W_inv_A, self.b)

    # ---------------------------------------------------------------- sweeps
    def _update_slice(self, t: int) -> None:
        p = self.p
        for _ in range(max(p.max_repeats, 1)):
            self._set_message(t)
            b = self._belief(t)
            self.b[t] = b
            step = b - self.xhat[t]
            self.xhat[t] = self.xhat[t] + p.alpha * step
            if float(step @ step) <= p.repeat_threshold ** 2:
                break

    def sweep(self) -> np.ndarray:
        """One sweep from the current beliefs, damped toward them; the next sweep starts from
        its beliefs (xhat = b). Returns the beliefs it started from."""
        before = self.b.copy()
        self.xref = before
        if self.p.schedule == "parallel":
            self._sweep_parallel()
        else:
            self._sweep_sequential(first=not self._first_done)
        self._first_done = True
        self.xhat[:] = self.b
        return before

    def _sweep_sequential(self, first: bool) -> None:
        T = self.prob.T
        for t in range(1, T + 1):
            self._forward(t)
            if first and self.warm:
                # no backward messages yet: keep the warm start, only pass the messages on
                self._set_message(t)
                continue
            if first:
                # no backward information yet: start the slice at the forward message's mean
                self.xhat[t] = cholesky_solve(self.Sinv[t].copy(), self.Sinv_s[t])
            self._update_slice(t)
        for t in range(T - 1, 0, -1):
            self._backward(t)
            self._update_slice(t)

    def _sweep_parallel(self) -> None:
        """All task messages at xhat, the backward messages with them, then the beliefs
        forward from b_0 (:meth:`_unroll`)."""
        n = self.n
        st = self.linearisation.stacked(self.xhat)
        # every slice's task message with the damping factor, as _set_message, all at once
        lam = self.damping
        self.Ra[1:] = st["Ra"][1:]
        if lam > 0.0:
            idx = np.arange(2 * n)
            self.Ra[1:, idx, idx] += lam
            self.Ra[1:, :, -1] += lam * self.xref[1:]
        self._backward_pass()
        self._unroll()
        self.xhat[1:] = self.b[1:]

    def snapshot(self) -> tuple:
        """The beliefs, messages and linearisations, for :meth:`restore` (a rejected sweep);
        the parallel schedule keeps no forward messages."""
        forward = self.Sa.copy() if self.p.schedule == "sequential" else None
        return self.b.copy(), self.Va.copy(), forward, list(self.linearisation.lin)

    def restore(self, saved: tuple) -> None:
        b, Va, Sa, lin = saved
        self.b[:] = b
        self.xhat[:] = b
        self.Va[:] = Va
        if Sa is not None:
            self.Sa[:] = Sa
        self.linearisation.lin = list(lin)

    # ---------------------------------------------------------------- cost
    def costs(self, x: np.ndarray) -> tuple[float, float]:
        """(task cost, control cost) of trajectory x (T+1, 2n), which must equal self.xhat
        (the task terms use the linearisations at xhat, :meth:`TrajectoryLinearisation.
        task_cost`). Slice 0 is fixed and not counted."""
        task = self.linearisation.task_cost(x)
        d = x[1:] - x[:-1] @ self.A.T
        control = float(np.einsum("ti,ij,tj->", d, self.W_inv, d))
        return task, control

    # ---------------------------------------------------------------- damping
    def run(self, started_s: float | None = None) -> AicoResult:
        """Sweep until convergence (see the module docstring); wall times count from
        ``started_s`` (``time.perf_counter``; default now)."""
        t0 = time.perf_counter() if started_s is None else started_s
        p = self.p
        sweeps: list[Sweep] = []
        best_cost = np.inf
        saved = None
        start = (None, None)
        if self.warm:
            # a warm start is the first accepted trajectory: a sweep must improve on it
            best_cost = float(sum(self.costs(self.b)))
            saved = self.snapshot()
            start = (best_cost, time.perf_counter() - t0)
        stop = "max_sweeps"
        converged = False
        for k in range(p.max_sweeps):
            before = self.sweep()
            task_c, control_c = self.costs(self.b)
            cost = task_c + control_c
            change = float(np.abs(self.b[:, :self.n] - before[:, :self.n]).max())
            accepted = bool(cost <= best_cost or saved is None)
            used = self.damping
            sweeps.append(Sweep(k, cost, task_c, control_c, time.perf_counter() - t0, accepted,
                                used, change))
            log.debug("sweep %d: cost %.6g (task %.6g, control %.6g), change %.3g, damping "
                      "%.3g, %s", k, cost, task_c, control_c, change, used,
                      "accepted" if accepted else "rejected")
            if accepted:
                previous, best_cost = best_cost, cost
                saved = self.snapshot()
                self.damping = max(used / 10.0, p.min_damping) if used > 0 else 0.0
                # a small change with a small gain, not a heavily damped step
                settled = (used <= 10.0 * p.min_damping
                           and previous - cost <= p.cost_tolerance * abs(previous))
                if (k > 0 or self.warm) and change < p.tolerance and settled:
                    stop, converged = "converged", True
                    break
            else:
                self.restore(saved)
                if change < p.tolerance and used <= p.min_damping:
                    # even a lightly damped sweep neither moves nor improves the trajectory
                    stop, converged = "converged", True
                    break
                self.damping = max(used * 10.0, p.min_damping) or 1.0
                if self.damping > p.max_damping:
                    stop = "damping_exhausted"
                    break
        # the task messages of the final estimate, for the feedback law
        R_plan, r_plan = self.linearisation.planned_messages(self.xhat)
        V_inv = 0.5 * (self.Vinv + np.swapaxes(self.Vinv, 1, 2))
        return AicoResult(self.b.copy(), self.xhat.copy(), V_inv, self.Vinv_v.copy(), R_plan,
                          r_plan, tuple(sweeps), stop, converged, time.perf_counter() - t0,
                          *start)


def solve(problem: Problem, params: AicoParameters | None = None,
          init: np.ndarray | None = None) -> AicoResult:
    """Run AICO sweeps on ``problem`` until convergence (see the module docstring).

    ``init`` (T+1, 2n): an initial trajectory (warm start); without it every slice starts at
    x0 and the first forward sweep at the forward messages' means.
    """
    t0 = time.perf_counter()
    return AicoSolver(problem, params, init).run(t0)
