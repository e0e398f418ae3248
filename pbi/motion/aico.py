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

the most likely x_t given b_{t-1} and everything after t (see :meth:`AicoSolver._unroll`; the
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
from dataclasses import dataclass
from typing import Never

import numpy as np

from pbi.control.cholesky import cholesky_half_solve, cholesky_solve
from pbi.control.eq8 import BackwardMessage
from pbi.motion import messages
from pbi.motion.linearisation import TrajectoryLinearisation
from pbi.motion.trajectory_problem import Problem

log = logging.getLogger(__name__)

START_PRECISION = 1e12
SCHEDULES = ("sequential", "parallel")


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


def _not_positive_definite(t: int) -> Never:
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
                 init: np.ndarray | None = None) -> None:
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
        control = float(((d @ self.W_inv) * d).sum())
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
        start: tuple[float | None, float | None] = (None, None)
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
                assert saved is not None  # a sweep is accepted while nothing is saved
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
