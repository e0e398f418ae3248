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
slice within that distance uses the linearisation's first-order prediction of phi. In the first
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
from scipy.linalg import blas, lapack

from pbi.belief.internal_model import InternalModel
from pbi.control.eq8 import BackwardMessage, PhaseSpace
from pbi.control.tasks.base import TaskVariable
from pbi.motion import messages

log = logging.getLogger(__name__)

START_PRECISION = 1e12


@dataclass
class ScheduledTask:
    """A task variable with its precisions per time slice: ``rho`` (T+1,), ``nu`` (T+1,).

    ``live`` tasks (COL, LIM) are evaluated at the current state again when the trajectory is
    executed; the others' messages along the plan are folded into the feedback law.
    """

    task: TaskVariable
    rho: np.ndarray
    nu: np.ndarray
    live: bool = False
    #: for a collision task: (T+1, K) bool, which of its pairs count at each slice
    pair_masks: np.ndarray | None = None

    def active(self, t: int) -> bool:
        return self.rho[t] > 0.0 or self.nu[t] > 0.0

    def prepare(self, t: int) -> None:
        """Set the task's per-slice state (its pair mask) before evaluating it at slice t."""
        if self.pair_masks is not None:
            self.task.pair_mask = self.pair_masks[t]


@dataclass
class Problem:
    """A trajectory problem: start state x0 (2n,), horizon T, scheduled tasks, the model."""

    model: InternalModel
    x0: np.ndarray
    T: int
    tasks: list[ScheduledTask]
    phase: PhaseSpace
    name: str = "problem"
    #: for reports: what the problem is about (object ids, targets)
    info: dict = field(default_factory=dict)

    def schedule(self, task: TaskVariable, rho=0.0, nu=0.0, live: bool = False) -> ScheduledTask:
        """Add ``task`` with precisions per slice (scalars or arrays of T+1)."""
        st = ScheduledTask(task, _profile(rho, self.T), _profile(nu, self.T), live)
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


class _Linearisation:
    """The tasks active at a slice linearised at q0 (the xhat they were computed at).

    ``items``: (k, phi, J) per task. The conditioned rows of all tasks stacked, J_q with
    errors e = y* - phi(q0) and precisions w (each task's rho repeated over its rows), give
    the quadratic model of the state part of the task cost at q = q0 + dq,

        sum_i rho_i |e_i - J_i dq|^2 = c_q - 2 g_q . dq + dq^T H_q dq,
        H_q = J_q^T W J_q,  g_q = J_q^T W e,  c_q = e^T W e,

    and the velocity-conditioned rows J_v with targets y_v and precisions w_v that of the
    velocity part, c_v - 2 g_v . qdot + qdot^T H_v qdot (H_v = J_v^T W_v J_v, g_v = J_v^T W_v
    y_v, c_v = y_v^T W_v y_v). The task message is R = blockdiag(H_q, H_v),
    r = (g_q + H_q q0, g_v). One matrix product per block instead of one per task, and one
    per block for many slices at once (:meth:`many`; :meth:`at` is one slice).
    """

    __slots__ = ("q", "items", "Ra", "R", "r", "Hq", "gq", "cq", "Hv", "gv", "cv")

    @classmethod
    def at(cls, q: np.ndarray, items: list, tasks: list, t: int) -> _Linearisation:
        """The linearisation of slice t at q (n,) from its items [(k, phi, J)]."""
        return cls.many(q[None, :], [items], tasks, [t])[0]

    @classmethod
    def many(cls, qs: np.ndarray, items: list[list], tasks: list, ts: list[int]) -> list:
        """The linearisations of several slices ``ts`` at qs (S, n) with items [(k, phi, J)]
        each, whose tasks and precisions agree (the same k, rho and nu in the same order): the
        same quantities as the constructor's, computed stacked over the slices."""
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


def _not_positive_definite(t: int):
    raise np.linalg.LinAlgError(f"backward message at slice {t}: W^-1 + V^-1 + R is not "
                                "positive definite")


def _symmetric_into(out: np.ndarray, M: np.ndarray) -> None:
    """out = [(P + P^T)/2  p] for M = [P p] (2n, 2n+1): rounding leaves P slightly asymmetric."""
    P = M[:, :-1]
    np.add(P, P.T, out=out[:, :-1])
    out[:, :-1] *= 0.5
    out[:, -1] = M[:, -1]


def _factor(K: np.ndarray, scratch: bool) -> tuple[np.ndarray, int]:
    """A Cholesky factor of symmetric K from its lower triangle, and which triangle of the
    returned array holds it (1: lower, L; 0: upper, L^T). A C-contiguous ``scratch`` K is
    factored in place: its transpose is the same matrix in Fortran order, whose upper triangle
    is K's lower one (no copy)."""
    if scratch and K.flags.c_contiguous:
        c, info = lapack.dpotrf(K.T, lower=0, clean=0, overwrite_a=1)
        lower = 0
    else:
        c, info = lapack.dpotrf(K, lower=1, clean=0)
        lower = 1
    if info != 0:
        raise np.linalg.LinAlgError(f"matrix is not positive definite (potrf info {info})")
    return c, lower


def _chol_solve(K: np.ndarray, B: np.ndarray, scratch: bool = False) -> np.ndarray:
    c, lower = _factor(K, scratch)
    x, _ = lapack.dpotrs(c, B, lower=lower)
    return x


def _chol_half_solve(K: np.ndarray, B: np.ndarray) -> np.ndarray:
    """L^-1 B for the Cholesky factor K = L L^T (one triangular solve); K is scratch."""
    c, lower = _factor(K, True)
    # BLAS trsm: LAPACK's trtrs wakes OpenBLAS's thread pool, which costs more than the solve
    if lower:
        return blas.dtrsm(1.0, c, B, lower=1)
    return blas.dtrsm(1.0, c, B, lower=0, trans_a=1)  # c = L^T: L^-1 B = (L^T)^-T B


class Aico:
    """The solver's state for one problem; :func:`solve` runs it."""

    def __init__(self, problem: Problem, params: AicoParameters | None = None,
                 init: np.ndarray | None = None):
        self.p = params or AicoParameters()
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
        self.first_done = False
        self.xhat = self.b.copy()
        self.xref = self.xhat.copy()
        self.lin: list[_Linearisation | None] = [None] * (T + 1)
        self._stack: dict | None = None
        self.damping = self.p.damping
        #: per slice, the indices of the scheduled tasks active there
        self.active = [[k for k, st in enumerate(problem.tasks) if st.active(t)]
                       for t in range(T + 1)]
        #: per slice, its tasks with their precisions (slices that agree are linearised
        #: together by linearise_many)
        self._layout = [tuple((k, problem.tasks[k].rho[t], problem.tasks[k].nu[t])
                              for k in self.active[t]) for t in range(T + 1)]
        self.Sinv[0] = START_PRECISION * np.eye(self.n2)
        self.Sinv_s[0] = START_PRECISION * problem.x0

    # ---------------------------------------------------------------- tasks
    def linearise(self, t: int, exact: bool = False) -> _Linearisation:
        """(phi, J) of the tasks active at t at xhat_t, reused while xhat_t moved less than
        ``relinearise_rad`` since (``exact``: only if it did not move at all)."""
        q = self.xhat[t, :self.n]
        lin = self.lin[t]
        tol = 0.0 if exact else self.p.relinearise_rad
        if lin is not None and np.abs(lin.q - q).max() <= tol:
            return lin
        model = self.prob.model
        model.set_q(q)
        tasks = self.prob.tasks
        items = []
        for k in self.active[t]:
            tasks[k].prepare(t)
            phi, J = tasks[k].task.evaluate(model)
            items.append((k, phi, J))
        lin = _Linearisation.at(q, items, tasks, t)
        self.lin[t] = lin
        return lin

    def linearise_many(self, ts: list[int]) -> None:
        """Linearise the slices ``ts`` at xhat, as :meth:`linearise` does one by one, with each
        task evaluated at all of them in one go (:meth:`TaskVariable.gather` at each slice's
        forward kinematics, then :meth:`TaskVariable.evaluate_gathered`): the collision task's
        distance bounds and the joint limits are then computed for all slices at once."""
        if not ts:
            return
        model, tasks, n = self.prob.model, self.prob.tasks, self.n
        gathered: dict[int, list] = {k: [] for k in range(len(tasks))}
        xhat, set_q, active = self.xhat, model.set_q, self.active
        for t in ts:
            set_q(xhat[t, :n])
            for k in active[t]:
                st = tasks[k]
                if st.pair_masks is not None:
                    st.prepare(t)
                gathered[k].append((t, st.task.gather(model)))
        values: dict[tuple[int, int], tuple] = {}
        for k, entries in gathered.items():
            if not entries:
                continue
            st = tasks[k]

            def redo(i: int, entries=entries, st=st) -> None:
                t = entries[i][0]
                model.set_q(self.xhat[t, :n])
                st.prepare(t)

            results = st.task.evaluate_gathered(model, [g for _, g in entries], redo)
            for (t, _), (phi, J) in zip(entries, results, strict=True):
                values[t, k] = (phi, J)
        # slices with the same tasks and precisions get their linearisations stacked
        groups: dict[tuple, list[int]] = {}
        for t in ts:
            groups.setdefault(self._layout[t], []).append(t)
        for group in groups.values():
            items = [[(k, *values[t, k]) for k in self.active[t]] for t in group]
            lins = _Linearisation.many(self.xhat[group, :n], items, tasks, group)
            for t, lin in zip(group, lins, strict=True):
                self.lin[t] = lin

    def task_message(self, t: int, which: str = "all") -> tuple[np.ndarray, np.ndarray, float]:
        """(R_t, r_t, task cost at xhat_t) from the cached linearisation.

        ``which``: "all" tasks, or "plan" (the non-live tasks only, for execution).
        """
        lin = self.linearise(t)
        if which == "all":
            return lin.R.copy(), lin.r.copy(), lin.cost(self.xhat[t])
        tasks = self.prob.tasks
        planned = [(k, phi, J) for k, phi, J in lin.items if not tasks[k].live]
        if len(planned) == len(lin.items):
            return lin.R.copy(), lin.r.copy(), lin.cost(self.xhat[t])
        plan = _Linearisation.at(lin.q, planned, tasks, t)
        return plan.R.copy(), plan.r.copy(), plan.cost(self.xhat[t])

    def planned_messages(self) -> tuple[np.ndarray, np.ndarray]:
        """(R, r) (T+1, 2n, 2n), (T+1, 2n) of the non-live tasks at every slice, linearised at
        xhat: :meth:`task_message` (t, "plan") for all slices, the slices with the same tasks
        and precisions stacked."""
        T, n, tasks = self.prob.T, self.n, self.prob.tasks
        Ra = np.zeros((T + 1, 2 * n, 2 * n + 1))
        self.linearise_many([t for t in range(T + 1) if self.lin[t] is None
                             or np.abs(self.lin[t].q - self.xhat[t, :n]).max()
                             > self.p.relinearise_rad])
        groups: dict[tuple, list[int]] = {}
        planned: dict[int, list] = {}
        for t in range(T + 1):
            planned[t] = [it for it in self.lin[t].items if not tasks[it[0]].live]
            if planned[t]:
                key = tuple((k, tasks[k].rho[t], tasks[k].nu[t]) for k, _, _ in planned[t])
                groups.setdefault(key, []).append(t)
        for group in groups.values():
            qs = np.array([self.lin[t].q for t in group])
            lins = _Linearisation.many(qs, [planned[t] for t in group], tasks, group)
            Ra[group] = [lin.Ra for lin in lins]
        return Ra[:, :, :-1].copy(), Ra[:, :, -1].copy()

    def _set_message(self, t: int) -> None:
        lin = self.linearise(t)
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

    # ---------------------------------------------------------------- messages
    def _forward(self, t: int) -> None:
        P = self.Sa[t - 1] + self.Ra[t - 1]  # [P p]
        Pp = self.A_inv_T @ P  # [A^-T P  p'], then P' = A^-T P A^-1
        rhs = self._rhs
        np.matmul(Pp[:, :-1], self.A_inv, out=self._sq)
        rhs[:, :-1] = self._sq
        rhs[:, -1] = Pp[:, -1]
        # P' K^-1 [P' p'] = Y^T [Y y] with [Y y] = L^-1 [P' p'], K = L L^T
        Y = _chol_half_solve(self.W_inv + self._sq, rhs)
        _symmetric_into(self.Sa[t], rhs - Y[:, :-1].T @ Y)

    def _backward(self, t: int) -> None:
        """V_t^-1, V_t^-1 v_t from slice t+1 (:func:`pbi.motion.messages.backward_step`),
        keeping the factor of slice t+1's K for :meth:`_unroll`.

        Not symmetrised here: the asymmetry rounding leaves stays below 1e-13 relative over
        400 slices (paper-scene reach and place), and the Cholesky factorisations read one
        triangle; :func:`solve` symmetrises what it returns."""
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
        return _chol_solve(M[:, :-1], M[:, -1])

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

    def sweep(self, first: bool) -> None:
        if self.p.schedule == "parallel":
            self._sweep_parallel()
            return
        T = self.prob.T
        for t in range(1, T + 1):
            self._forward(t)
            if first and self.warm:
                # no backward messages yet: keep the warm start, only pass the messages on
                self._set_message(t)
                continue
            if first:
                # no backward information yet: start the slice at the forward message's mean
                self.xhat[t] = _chol_solve(self.Sinv[t].copy(), self.Sinv_s[t])
            self._update_slice(t)
        for t in range(T - 1, 0, -1):
            self._backward(t)
            self._update_slice(t)

    def _sweep_parallel(self) -> None:
        """All task messages at xhat, the backward messages with them, then the beliefs
        forward from b_0 (:meth:`_unroll`)."""
        T, n = self.prob.T, self.n
        st = self._stacked()
        far = np.abs(st["q"][1:] - self.xhat[1:, :n]).max(axis=1) > self.p.relinearise_rad
        moved = [t for t in range(1, T + 1) if self.lin[t] is None or far[t - 1]]
        if moved:
            self.linearise_many(moved)
            st = self._stacked(moved)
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

    def snapshot(self) -> tuple:
        """The beliefs, messages and linearisations, for :meth:`restore` (a rejected sweep);
        the parallel schedule keeps no forward messages."""
        forward = self.Sa.copy() if self.p.schedule == "sequential" else None
        return self.b.copy(), self.Va.copy(), forward, list(self.lin)

    def restore(self, saved: tuple) -> None:
        b, Va, Sa, lin = saved
        self.b[:] = b
        self.xhat[:] = b
        self.Va[:] = Va
        if Sa is not None:
            self.Sa[:] = Sa
        self.lin = list(lin)

    # ---------------------------------------------------------------- cost
    def task_cost(self, t: int) -> float:
        """sum_i rho_i |y*_i - phi_i|^2 + nu_i |ydot*_i - J_i qdot|^2 at xhat_t.

        phi at xhat_t is the linearisation's first-order prediction phi(q0) + J (q - q0) while
        xhat_t is within ``relinearise_rad`` of q0 (exact to O(|q - q0|^2)), else evaluated.
        """
        return self.linearise(t).cost(self.xhat[t])

    def _stacked(self, rows: list[int] | None = None) -> dict:
        """The slices' linearisations stacked (q, Hq, Hv, gq, gv, c = c_q + c_v, the task
        message [R r]); a row is
        refreshed when its slice's linearisation is another object than the one it holds
        (checked for ``rows`` only, if given)."""
        T, n = self.prob.T, self.n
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

    def costs(self, x: np.ndarray) -> tuple[float, float]:
        """(task cost, control cost) of trajectory x (T+1, 2n), which must equal self.xhat
        (the task terms use the linearisations at xhat). Slice 0 is fixed and not counted.

        The slices that moved more than ``relinearise_rad`` since their linearisation are
        linearised again; then every slice's :meth:`_Linearisation.cost` is evaluated at once,
        stacked over the slices.
        """
        T, n = self.prob.T, self.n
        st = self._stacked()
        far = np.abs(st["q"][1:] - self.xhat[1:, :n]).max(axis=1) > self.p.relinearise_rad
        moved = [t for t in range(1, T + 1) if self.lin[t] is None or far[t - 1]]
        self.linearise_many(moved)
        st = self._stacked(moved)
        dq = x[1:, :n] - st["q"][1:]
        qd = x[1:, n:]
        task = float(st["c"][1:].sum()
                     - 2.0 * (np.einsum("ti,ti->", st["gq"][1:], dq)
                              + np.einsum("ti,ti->", st["gv"][1:], qd))
                     + np.einsum("ti,tij,tj->", dq, st["Hq"][1:], dq)
                     + np.einsum("ti,tij,tj->", qd, st["Hv"][1:], qd))
        d = x[1:] - x[:-1] @ self.A.T
        control = float(np.einsum("ti,ij,tj->", d, self.W_inv, d))
        return task, control


def solve(problem: Problem, params: AicoParameters | None = None,
          init: np.ndarray | None = None) -> AicoResult:
    """Run AICO sweeps on ``problem`` until convergence (see the module docstring).

    ``init`` (T+1, 2n): an initial trajectory (warm start); without it every slice starts at
    x0 and the first forward sweep at the forward messages' means.
    """
    t0 = time.perf_counter()
    s = Aico(problem, params, init)
    p = s.p
    if p.schedule not in ("sequential", "parallel"):
        raise ValueError(f"schedule: expected 'sequential' or 'parallel', got {p.schedule!r}")
    sweeps: list[Sweep] = []
    best_cost = np.inf
    saved = None
    start = (None, None)
    if s.warm:
        # a warm start is the first accepted trajectory: a sweep must improve on it
        best_cost = float(sum(s.costs(s.b)))
        saved = s.snapshot()
        start = (best_cost, time.perf_counter() - t0)
    stop = "max_sweeps"
    converged = False
    for k in range(p.max_sweeps):
        before = s.b.copy()
        s.xref = before
        s.sweep(first=not s.first_done)
        s.first_done = True
        # the sweep's result is its beliefs: the next sweep linearises there
        s.xhat[:] = s.b
        task_c, control_c = s.costs(s.b)
        cost = task_c + control_c
        change = float(np.abs(s.b[:, :s.n] - before[:, :s.n]).max())
        accepted = bool(cost <= best_cost or saved is None)
        used = s.damping
        sweeps.append(Sweep(k, cost, task_c, control_c, time.perf_counter() - t0, accepted,
                            s.damping, change))
        log.debug("sweep %d: cost %.6g (task %.6g, control %.6g), change %.3g, damping %.3g, %s",
                  k, cost, task_c, control_c, change, s.damping,
                  "accepted" if accepted else "rejected")
        if accepted:
            previous, best_cost = best_cost, cost
            saved = s.snapshot()
            s.damping = max(s.damping / 10.0, p.min_damping) if s.damping > 0 else 0.0
            # a small change with a small gain, not a heavily damped step
            settled = (used <= 10.0 * p.min_damping
                       and previous - cost <= p.cost_tolerance * abs(previous))
            if (k > 0 or s.warm) and change < p.tolerance and settled:
                stop, converged = "converged", True
                break
        else:
            if change < p.tolerance and used <= p.min_damping:
                # even a lightly damped sweep neither moves nor improves the trajectory
                stop, converged = "converged", True
                s.restore(saved)
                break
            s.restore(saved)
            s.damping = max(s.damping * 10.0, p.min_damping) or 1.0
            s.first_done = True
            if s.damping > p.max_damping:
                stop = "damping_exhausted"
                break
    # the task messages of the final estimate, for the feedback law
    R_plan, r_plan = s.planned_messages()
    V_inv = 0.5 * (s.Vinv + np.swapaxes(s.Vinv, 1, 2))
    return AicoResult(s.b.copy(), s.xhat.copy(), V_inv, s.Vinv_v.copy(), R_plan, r_plan,
                      tuple(sweeps), stop, converged, time.perf_counter() - t0, *start)
